"""Sphinx extension of the book: keep pages free of scripts that are duplicated or unused, and give
every figure an alt text a reader can use.

sphinx-thebe (loaded by Jupyter Book) declares its configuration twice per page, which throws
in the browser, and points at a CDN; the book never launches thebe, so its scripts are removed.
A notebook's figure is an image output whose alt text myst-nb leaves as its file's hash; it gets
the first sentence of its caption (the next paragraph that starts "Figure N"), else the title of
its section.
"""

from __future__ import annotations

import re

from docutils import nodes

#: A caption paragraph: "Figure 3." or "Figure 1 (the paper's Fig. 7)." at its start.
_CAPTION = re.compile(r"^Figure \d+(?: \([^)]*\))?\.?\s*")
#: How long an alt text may be: a sentence, not the whole caption.
ALT_CHARS = 200


def _alt_from(caption: str) -> str:
    text = _CAPTION.sub("", caption).strip()
    first = re.split(r"(?<=[.!?])\s", text, maxsplit=1)[0]
    return first if len(first) <= ALT_CHARS else first[:ALT_CHARS].rsplit(" ", 1)[0] + " ..."


def _needs_alt(img: nodes.image) -> bool:
    alt = img.get("alt", "")
    return not alt or bool(re.fullmatch(r"[0-9a-f]{16,}(\.\w+)?|.*/[0-9a-f]{16,}\.\w+", alt))


def _alt_texts(app, doctree):  # noqa: ARG001 (Sphinx's signature)
    """Each image without a meaningful alt text gets its caption's first sentence or its section's title."""
    order = [n for n in doctree.findall(lambda n: isinstance(n, nodes.image | nodes.paragraph | nodes.section))]
    for i, img in enumerate(order):
        if not isinstance(img, nodes.image) or not _needs_alt(img):
            continue
        after = order[i + 1:]
        end = next((j for j, n in enumerate(after) if isinstance(n, nodes.section)), len(after))
        caption = next((n.astext() for n in after[:end] if isinstance(n, nodes.paragraph)
                        and _CAPTION.match(n.astext())), None)  # within its own section
        section = next((n for n in reversed(order[:i]) if isinstance(n, nodes.section)), None)
        title = section[0].astext() if section is not None and len(section) else "A figure"
        img["alt"] = _alt_from(caption) if caption else f"Figure: {title}"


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
    app.connect("doctree-read", _alt_texts)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
