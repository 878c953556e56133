"""The book's offline assets: MathJax, require.js, the widgets' HTML manager and plotly.js copied
beside the pages, and the source archive of the commit that built it."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from .notebooks import GENERATED
from .params import ROOT

__all__ = ["VENDOR", "vendor", "source_archive"]

VENDOR = ROOT / "book" / "_vendor"


def vendor(dest: Path = VENDOR) -> Path:
    """Copy MathJax, require.js, the widgets HTML manager (npm) and plotly.js (pip) into ``dest``."""
    import plotly

    nm = ROOT / "node_modules"
    if not (nm / "mathjax").exists():
        raise FileNotFoundError("node_modules is missing: run `npm ci` (make book does)")
    dest.mkdir(parents=True, exist_ok=True)
    copies = {
        nm / "mathjax" / "es5": dest / "mathjax",
        nm / "@jupyter-widgets" / "html-manager" / "dist": dest / "html-manager",
    }
    for src, dst in copies.items():
        if not dst.exists():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.map"))
    shutil.copy2(nm / "requirejs" / "require.js", dest / "require.js")
    shutil.copy2(Path(plotly.__file__).parent / "package_data" / "plotly.min.js", dest / "plotly.min.js")
    shutil.copy2(ROOT / "book" / "favicon.png", dest / "favicon.ico")  # pages without a link (the redirect) ask for it
    # the html manager asks require.js for its own modules: point them at the local copy; and it
    # typesets labels with the MathJax 2 API (MathJax.Hub.Queue), which MathJax 3 lacks: map it
    (dest / "require-config.js").write_text(
        "window.require && require.config({paths: {'@jupyter-widgets/html-manager/dist/libembed-amd':"
        " document.currentScript.src.replace(/require-config\\.js.*$/, 'html-manager/libembed-amd')}});\n"
        "document.addEventListener('DOMContentLoaded', function () {\n"
        "  var mj = window.MathJax;\n"
        "  if (mj && !mj.Hub) mj.Hub = {Queue: function () {\n"
        "    for (var i = 0; i < arguments.length; i++) {\n"
        "      var job = arguments[i];\n"
        "      if (Array.isArray(job) && job[0] === 'Typeset' && window.MathJax.typesetPromise)\n"
        "        window.MathJax.typesetPromise(job[2] ? [job[2]] : undefined);\n"
        "    }\n"
        "  }};\n"
        "});\n"
    )
    return dest


def source_archive(dest: Path = VENDOR, note: Path = GENERATED / "source.md") -> Path | None:
    """The repository as the book's build saw it (``git archive`` of HEAD), linked from the intro
    so that a reader of the offline book has the code that computed it; None outside a git clone.

    ``note`` (included by the intro) names the commit and, where the clone's ``origin`` is a web
    address, links the repository; a clone of a local folder has no public address to link.
    """
    out = dest / "legmodel-source.tar.gz"
    dest.mkdir(parents=True, exist_ok=True)
    note.parent.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run(["git", "archive", "--format=tar.gz", "--prefix=legmodel/", "-o", str(out), "HEAD"],
                       cwd=ROOT, check=True, capture_output=True)
        commit = _git("log", "-1", "--format=%h (%cs)")
    except (OSError, subprocess.CalledProcessError):
        print("book: not a git clone, so the book offers no source archive")
        note.write_text("This book was built outside a git clone, so it carries no source archive.\n")
        return None
    origin = _git("remote", "get-url", "origin", check=False)
    web = origin if origin.startswith(("https://", "http://")) else None
    note.write_text(f"This build is of commit `{commit}`"
                    + (f" of the repository <{web.removesuffix('.git')}>" if web else
                       " (its clone has no public web address to link; the archive below is the code)")
                    + ".\n")
    return out


def _git(*args: str, check: bool = True) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, check=check, capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else ""
