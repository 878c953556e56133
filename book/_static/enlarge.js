// Click a figure to see it at full size (an overlay; click or Escape closes it). On a narrow
// screen the figure is shown at its own width and the overlay pans, so that its text is legible.
document.addEventListener('DOMContentLoaded', function () {
  var box = document.createElement('div');
  box.className = 'figure-overlay';
  box.style.cssText = 'display:none;position:fixed;inset:0;z-index:2000;background:rgba(0,0,0,0.85);' +
    'cursor:zoom-out;overflow:auto;-webkit-overflow-scrolling:touch';
  var big = document.createElement('img');
  var hint = document.createElement('div');
  hint.style.cssText = 'position:fixed;top:0;left:0;right:0;padding:4px;text-align:center;color:white;' +
    'font:13px sans-serif;background:rgba(0,0,0,0.6)';
  box.appendChild(big);
  box.appendChild(hint);
  document.body.appendChild(box);
  var close = function () { box.style.display = 'none'; };
  box.addEventListener('click', close);
  document.addEventListener('keydown', function (e) { if (e.key === 'Escape') close(); });
  document.querySelectorAll('.cell_output img').forEach(function (img) {
    img.style.cursor = 'zoom-in';
    img.title = 'click to enlarge';
    img.addEventListener('click', function () {
      var narrow = window.innerWidth < 800;
      big.src = img.src;
      big.style.cssText = narrow
        ? 'display:block;background:white;margin:28px 0 0 0;max-width:none;width:' +
          Math.max(img.naturalWidth, 800) + 'px'
        : 'display:block;background:white;margin:2vh auto;max-width:96vw;max-height:96vh';
      hint.textContent = narrow ? 'drag to pan, tap to close' : 'click or Escape to close';
      box.style.display = 'block';
      box.scrollTo(0, 0);
    });
  });
});
