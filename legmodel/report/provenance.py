"""Where each reported optimum came from, in words: rebuilt from a search's archive or searched in
this build (the search chapter's first section). The text says only what the result files record."""

from __future__ import annotations

import json
from collections.abc import Mapping

from ..search.basins import rebuilt

__all__ = ["provenance_text", "ranked_levels", "levels_caption", "shipped_text", "seeds_text", "SEEDS_AGREE"]

#: The seeds of the deep search agree on a configuration when every final objective is within this
#: share of the best of them (the issue's target: 0.1 %).
SEEDS_AGREE = 1e-3


def _archives(attrs: Mapping) -> list[dict]:
    return json.loads(attrs["search_archives"]) if rebuilt(attrs) else []


def _search_line(archives: list[dict]) -> str:
    """The searches behind the archive, one clause each."""
    parts = []
    for a in archives:
        when = (a.get("written") or "?")[:10]
        commit = (a.get("git_commit") or "unknown")[:8]
        wall = a.get("wall_s")
        final = f" and ranked on {a['mesh'][-1]}" if a.get("mesh") and a["mesh"][-1] != a["level"] else ""
        counts = a.get("starts_all") or [a["starts"]]  # config 0, without a design, has fewer
        many = f"{min(counts)}" if min(counts) == max(counts) else f"{min(counts)}-{max(counts)}"
        parts.append(f"seed {a['seed']}, {many} starts per configuration, carried to {a['level']} "
                     f"segments{final} "
                     f"(archive {a['archive']}, written {when} at commit {commit}"
                     + (f", {wall / 60:.0f} min on its machine)" if wall else ")"))
    return "; ".join(parts)


def provenance_text(results: Mapping[str, Mapping]) -> str:
    """Markdown: which configurations were rebuilt from an archive (and from which start, or from the
    paper's own start where that won) and which were searched here (``results``: label -> a result
    file's attributes)."""
    archived = {c: a for c, a in results.items() if rebuilt(a)}
    searched = [c for c in results if c not in archived]
    if not archived:
        from ..search.rebuild import covers, shipped

        held = covers(shipped())
        what = f"the shipped archives hold {held}" if shipped() else "none is shipped with this copy"
        return (f"No archive covers this build's problem ({what}): every configuration below was searched in this "
                "build, from the starts drawn in Figure 1.")
    seen: dict[str, dict] = {}
    for a in archived.values():
        for s in _archives(a):
            seen.setdefault(s["archive"], {**s, "starts_all": []})["starts_all"].append(s["starts"])
    lines = [f"The global search was run once, deeply, and its basins shipped as an archive: "
             f"{_search_line(list(seen.values()))}. This build did not search again: for each configuration it "
             "solved only the paper's own start on the first mesh and carried it to the archive's ranking level, "
             "to check it against the archive's record of the same start; then it took the archive's result "
             "and solved it again on the final mesh with the code at hand, or refined the archive's candidates "
             "where that failed, and verified what it reports."]
    for c, a in archived.items():
        origin = str(a.get("optimum_origin", ""))
        reason = str(a.get("optimum_reason", ""))
        where = origin if origin == "the paper's own start" else f"the archive: {origin}"
        lines.append(f"- config {c}: from {where}" + (f"; {reason}" if reason else "") + ".")
    if searched:
        lines.append(f"- config(s) {', '.join(searched)}: not covered by the archive; searched in this build.")
    lines.append("")
    lines.append("Figure 1 and the table below it draw the archive's starts (the search behind each result), "
                 "not solves of this build.")
    return "\n".join(lines)


def ranked_levels(results: Mapping[str, Mapping]) -> tuple[dict[str, list[dict]], int, int] | None:
    """The rebuilt configurations' start records, the first mesh and the ranking level (for
    ``plots_search.plot_levels``); None where no result was rebuilt from an archive."""
    archived = {c: a for c, a in results.items() if rebuilt(a)}
    if not archived:
        return None
    records = {c: a["starts"] if isinstance(a["starts"], list) else json.loads(a["starts"])
               for c, a in archived.items()}
    level = int(_archives(next(iter(archived.values())))[0]["level"])
    sizes = {int(k) for recs in records.values() for r in recs for k in r.get("levels", {})}
    first = min(sizes, default=level)
    return records, first, level


def levels_caption(records: Mapping[str, list[dict]], first: int, level: int, n_figure: int) -> str:
    """The caption of ``plot_levels`` for ``records`` (``ranked_levels``): what it draws, the seeds
    pooled and this build's own paper start named only where the records hold them."""
    seeds = sorted({r.get("seed") for recs in records.values() for r in recs if r.get("archive") is not None},
                   key=str)
    own = any(r.get("archive") is None for recs in records.values() for r in recs)
    pooled = (f"(its {len(seeds)} seeds' searches together)" if len(seeds) > 1 else
              f"(seed {seeds[0]})" if seeds else "")
    return (f"**Figure {n_figure}.** Every start the archive's search {pooled} carried to the ranking level"
            + (", and this build's own paper start where it won" if own else "")
            + f", one panel per configuration: its objective on the first mesh ({first} segments per task, across) "
            f"against the one on {level} segments (up), each in per cent above the best start there; marker by "
            "kind of start as in Figure 1, the star the start behind the reported result. The title gives Kendall's "
            "tau between the two rankings (1: the same order; 0: no agreement) and how many starts it counts. "
            "Where tau is far from 1 the first mesh alone would have picked the wrong basin; this is why every "
            "start is carried to the level before one is chosen.")


def shipped_text() -> str:
    """Markdown: how each shipped archive was made (command, machine, wall time, commit) and what it
    holds, read from its ``archive.json``; says so where none is shipped."""
    from ..search.rebuild import shipped

    folders = shipped()
    if not folders:
        return "**The shipped archive.** None is shipped with this copy: every build searches."
    lines = []
    for f in folders:
        try:
            d = json.loads((f / "archive.json").read_text())
        except (OSError, ValueError):
            lines.append(f"- `{f.name}`: its archive.json does not read.")
            continue
        m = d.get("machine") or {}
        cands = sum(len(e.get("candidates", [])) for e in d["configurations"].values())
        size = sum(p.stat().st_size for p in f.rglob("*") if p.is_file()) / 1e6
        command = " ".join(str(a) for a in d.get("command", []))
        on = f"{m.get('cores', '?')} cores of an {m.get('cpu', 'unknown processor')}" if m else "an unrecorded machine"
        lines.append(f"- `{f.name}`: `{command}` on {on}, {d['wall_s'] / 60:.0f} min wall time in "
                     f"{len(d.get('runs', [])) or 1} run(s) ({d.get('core_s', float('nan')) / 3600:.1f} core-hours "
                     f"of solves), package {d.get('package_version')} at commit {str(d.get('git_commit'))[:8]}, "
                     f"written {str(d.get('written'))[:10]}: seed {d['seed']}, {d['starts']} starts per "
                     f"configuration carried to {d['level']} segments and ranked on the final mesh; {cands} candidates "
                     f"kept ({size:.1f} MB).")
    return ("**The shipped archive.** The global search behind the paper-size results was run once and its "
            "best candidates per configuration are shipped with the package (`legmodel/search/archives/`); "
            "a build whose problem it covers re-derives and verifies every optimum from them (see the search "
            "chapter), any other build searches.\n\n"
            + "\n".join(lines))


def seeds_text(seeds) -> str:
    """Markdown: whether the archives' searches (``basins.seeds_table``, one row per configuration and
    archive) agree, per configuration: the spread of their final objectives against the best, and
    which seed is off where one is more than ``SEEDS_AGREE`` above it; "" with fewer than two seeds."""
    if seeds.empty or seeds.seed.nunique() < 2:
        return ""
    agree, off = [], []
    for label, g in seeds.groupby("config", sort=True):
        best = float(g["the search's final"].min())
        above = {int(r.seed): 100 * (float(r["the search's final"]) / best - 1) for _, r in g.iterrows()}
        far = {s: d for s, d in above.items() if d > 100 * SEEDS_AGREE}
        if far:
            off.append(f"config {label} ({'; '.join(f'seed {s}: {d:.2g} % above' for s, d in sorted(far.items()))})")
        else:
            agree.append(str(label))
    n = seeds.seed.nunique()
    text = f"**Do the {n} seeds agree?** "
    if agree:
        text += (f"On config{'s' * (len(agree) != 1)} {', '.join(agree)} every seed's search ends within "
                 f"{100 * SEEDS_AGREE:g} % of the best of them. ")
    if off:
        text += f"Not on {', '.join(off)}: a search of that seed alone would have reported a worse optimum. "
    return text + "The build starts from the best of all of them, so it is bound by none of these misses."
