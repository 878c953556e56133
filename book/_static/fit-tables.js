// A table still wider than its column (a phone, many columns) is set tighter, step by step:
// smaller type, then breaks inside headers and text, then smaller type again, last breaks inside
// row labels, so that no column is cut off at the edge.
// Widths change after load (web fonts, MathJax), so every table is watched as it resizes.
(function () {
  function box(t) {
    var c = t.parentElement;
    while (c && c !== document.body && getComputedStyle(c).overflowX === 'visible') c = c.parentElement;
    return c || document.body;
  }
  function overflows(t) {
    var c = box(t);
    return c.scrollWidth > c.clientWidth + 2;
  }
  var STEPS = ['tight', 'tighter', 'tightest', 'squeezed'];
  function tighten(t) {  // only ever tighter: a resize it causes cannot undo it
    STEPS.forEach(function (step) { if (overflows(t)) t.classList.add(step); });
  }
  function fit() {  // the window changed: start again from the page's own style
    document.querySelectorAll('.bd-article table').forEach(function (t) {
      STEPS.forEach(function (step) { t.classList.remove(step); });
      tighten(t);
    });
  }
  document.addEventListener('DOMContentLoaded', function () {
    var tables = document.querySelectorAll('.bd-article table');
    if (window.ResizeObserver) {
      var seen = new ResizeObserver(function (entries) {
        entries.forEach(function (e) { tighten(e.target); });
      });
      tables.forEach(function (t) { seen.observe(t); });
    }
    fit();
  });
  window.addEventListener('load', fit);
  var timer;
  window.addEventListener('resize', function () { clearTimeout(timer); timer = setTimeout(fit, 200); });
})();
