"""Sphinx extension of the book: keep pages free of scripts that are duplicated or unused.

sphinx-thebe (loaded by Jupyter Book) declares its configuration twice per page, which throws
in the browser, and points at a CDN; the book never launches thebe, so its scripts are removed.
"""

from __future__ import annotations


def _prune(app, pagename, templatename, context, doctree):  # noqa: ARG001 (Sphinx's signature)
    seen, kept = set(), []
    for js in context.get("script_files", []):
        name = str(js)
        body = getattr(js, "attributes", {}).get("body", "") or ""
        if "thebe" in name.lower() or "THEBE" in body:
            continue
        key = (name, body)
        if key not in seen:
            seen.add(key)
            kept.append(js)
    context["script_files"] = kept


def setup(app):
    app.connect("html-page-context", _prune, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
