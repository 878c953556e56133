"""``reproduce`` from an archive of the ``search`` command: every optimum re-derived and verified
from the basins the deep search found, instead of searching again.

An archive (``DIR/archive`` of a search: ``archive.json`` and ``candidates/``; the shipped ones
under ``ARCHIVES``) covers a configuration when its ``archive_key`` (the problem and the mesh,
not the breadth of the search) is the run specification's. Such a configuration solves only the
paper's own start on the first mesh (stages (a)-(d), start 0) and carries it to the level the
archive ranked on; there it is ranked with the archive's candidates (of every archive that
covers it: the seeds of one problem add up), and the best is refined to the final mesh and
verified as ``refinement.refine_chosen`` refines (its runner-up where it fails). The paper's start
is the check that the archive is not worse: where it wins, the line says so.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path

from ..model.spec import RunSpec, digest
from .ahead import Ahead, resolve_all
from .archive import DamagedUnit, archive_key, read_unit
from .groups import SOURCE_ATTR, Contexts, Slot
from .jobs import ResolveJob
from .ranking import MIDDLE_ITER, REFINE_MAX, Coarse, start_records
from .refinement import carry, passed, refine_chosen, result_objective
from .starts import StartPlan

__all__ = ["ARCHIVES", "SOURCE_ATTR", "Match", "shipped", "archive_folders", "covers", "find",
           "rebuild_step"]

#: The archives shipped with the package (``search`` runs of the paper's problem, one folder each).
ARCHIVES = Path(__file__).parent / "archives"


@dataclasses.dataclass
class Match:
    """The archives that cover one configuration (``entries``: folder, index and the configuration's
    entry of each), the ``level`` they ranked on, their ``source`` (a digest of their index entries:
    a result rebuilt from other candidates is rebuilt again) and the ``starts`` they searched in all.
    ``load`` reads the candidates: best first, numbered from 1 (0 is the paper's own start), each
    index's archive and start in ``origin``."""

    label: str
    level: int
    segments: int  # the final mesh's
    entries: list[tuple[Path, dict, dict]]
    source: str
    starts: int
    candidates: list[Coarse] = dataclasses.field(default_factory=list)
    final: Coarse | None = None  # the best search's refined result on the final mesh, where shipped
    origin: dict[int, str] = dataclasses.field(default_factory=dict)
    start_of: dict[int, tuple[str, int]] = dataclasses.field(default_factory=dict)  # index -> (archive, start)

    def load(self, say: Callable[[str], None]) -> bool:
        """Read the candidates (a damaged one named and left out), in the order of the final mesh
        (``_final_order``): whether any is left."""
        found, finals = [], []
        single = self.level == self.segments  # ranked on the final mesh itself: every unit a candidate
        for folder, data, entry in self.entries:
            recs = {r.get("index"): r for r in entry.get("records", [])}
            for c in _candidates(folder, entry, (self.level, self.segments), self.label, say):
                item = (c, _name(folder), data.get("seed"), recs.get(c.index, {}))
                (finals if c.last.segments == self.segments and not single else found).append(item)
        chosen = _final_order(found, self.segments)[:REFINE_MAX]
        self.origin = {j: _origin(c, name, seed) for j, (c, name, seed, _) in enumerate(chosen, start=1)}
        self.start_of = {j: (name, c.index) for j, (c, name, _, _) in enumerate(chosen, start=1) if c.index >= 0}
        self.candidates = [dataclasses.replace(c, index=j, start=StartPlan("archive", source=self.origin[j]))
                           for j, (c, _, _, _) in enumerate(chosen, start=1)]
        ok = [f for f in finals if f[0].last.success]
        if ok:
            c, name, seed, _ = min(ok, key=lambda f: f[0].last.objective)
            j = next((j for j, k in self.start_of.items() if k == (name, c.index)), len(self.candidates) + 1)
            self.origin.setdefault(j, _origin(c, name, seed))
            if c.index >= 0:
                self.start_of.setdefault(j, (name, c.index))
            self.final = dataclasses.replace(c, index=j, start=StartPlan("archive", source=self.origin[j]))
        return bool(self.candidates) or self.final is not None

    def records(self, index: int, ds, paper: dict) -> list[dict]:
        """The start records a rebuilt result keeps: every start of every archive that covers it (the
        search behind it: its first mesh's figures, ``levels``, the ranking level's objective as
        ``middle_objective``), the one refined now marked ``chosen``; ``paper``, the record of this
        run's own paper start, added (chosen) where it won (``index`` 0)."""
        out = []
        for folder, data, entry in self.entries:
            name = _name(folder)
            for rec in entry.get("records", []):
                r = {**rec, "archive": name, "seed": data.get("seed"), "chosen": self.start_of.get(index) == (
                    name, rec.get("index")),
                     "middle_objective": rec.get("levels", {}).get(str(self.level), {}).get("objective")}
                r.pop("refined_objective", None)
                r.pop("refined_converged", None)
                if r["chosen"]:
                    r.update(refined_objective=result_objective(ds), refined_converged=bool(ds.attrs["converged"]))
                out.append(r)
        if index == 0:
            out.append({**paper, "archive": None, "chosen": True, "refined_objective": result_objective(ds),
                        "refined_converged": bool(ds.attrs["converged"])})
        return out

    def summaries(self) -> list[dict]:
        """One line per archive that covers the configuration: its seed, breadth, level, what its
        search found and its rank agreement (the search chapter's table of seeds)."""
        keep = ("starts", "carried", "kendall_tau", "best_level", "final", "converged")
        return [{"archive": _name(f), "seed": d.get("seed"), "level": d.get("level"), "mesh": e.get("mesh"),
                 "wall_s": d.get("wall_s"),
                 "written": d.get("written"), "git_commit": d.get("git_commit"),
                 **{k: e.get(k) for k in keep}} for f, d, e in self.entries]

    def paper_level(self) -> float | None:
        """The lowest objective the archives' searches reached on the level from the paper's own
        start (start 0); None where none records it."""
        found = [r["levels"][str(self.level)]["objective"] for _, _, e in self.entries for r in e.get("records", [])
                 if r.get("index") == 0 and r.get("levels", {}).get(str(self.level), {}).get("converged")]
        return min(found, default=None)

    def line(self) -> str:
        """What the rebuild will start from."""
        names = ", ".join(sorted({_name(f) for f, _, _ in self.entries}))
        return (f"config {self.label}: rebuilt from the archive ({names}: {len(self.candidates)} candidate(s) on "
                f"{self.level} segments of {self.starts} starts), checked against the paper's own start")


def _origin(c: Coarse, name: str, seed: object) -> str:
    """A candidate's archive and start, in words (a result the certificate repaired has no start)."""
    return f"{name} start {c.index} (seed {seed})" if c.index >= 0 else f"{name} final result, {c.start.name}"


def _final_order(found: list[tuple], segments: int) -> list[tuple]:
    """Level candidates (unit, archive, seed, its start's record) in the order the archives' searches
    ranked them on the final mesh (``deep.final_ranking``: converged first, then those that got there,
    by objective; the level's objective only for a start never carried there), one per final optimum:
    the level does not rank the final mesh's optima."""
    def key(item: tuple) -> tuple[int, float]:
        c, rec = item[0], item[3]
        end = rec.get("levels", {}).get(str(segments))
        if end and end.get("objective") is not None:
            return (0 if end.get("converged") else 1), float(end["objective"])
        return 2, c.last.objective

    out: list[tuple] = []
    for item in sorted(found, key=key):
        k = key(item)
        if all(abs(k[1] - key(o)[1]) > 1e-4 * abs(key(o)[1]) or key(o)[0] != k[0] for o in out):
            out.append(item)
    return out


def _name(folder: Path) -> str:
    """An archive's name: its folder's, or the search's output folder's for ``DIR/archive``."""
    return folder.parent.name if folder.name == "archive" else folder.name


def shipped() -> list[Path]:
    """The shipped archives, in name order."""
    return archive_folders([ARCHIVES])


def archive_folders(paths: Sequence[str | Path]) -> list[Path]:
    """The archives under ``paths``: a folder holding ``archive.json``, or whose subfolders (one
    level down, as ``ARCHIVES`` and a search's ``DIR/archive``'s parent) do."""
    out: list[Path] = []
    for p in map(Path, paths):
        if (p / "archive.json").is_file():
            out.append(p)
        elif (p / "archive" / "archive.json").is_file():
            out.append(p / "archive")
        elif p.is_dir():
            out += sorted(q for q in p.iterdir() if (q / "archive.json").is_file())
    return out


#: archive.json as read, by (path, size, mtime): every specification of every group of a build asks
#: (the shipped index is 280 kB of JSON); a rewritten file is read again.
_READ: dict[tuple[str, int, int], dict] = {}


def _index(folder: Path, say: Callable[[str], None]) -> dict | None:
    """An archive's ``archive.json`` (read once while unchanged); None, said in one line, when it does
    not read. The caller must not change it."""
    path = folder / "archive.json"
    try:
        st = path.stat()
        key = (str(path), st.st_size, st.st_mtime_ns)
        if key not in _READ:
            data = json.loads(path.read_text())
            if not isinstance(data.get("configurations"), dict):
                raise ValueError("no configurations")
            _READ[key] = data
        return _READ[key]
    except (OSError, ValueError, AttributeError) as e:
        say(f"archive {folder}: its archive.json does not read ({type(e).__name__}: {e}); not used")
        return None


def covers(folders: Sequence[Path]) -> str:
    """What the archives hold, in a few words: their tasks, segments and seeds."""
    seen = []
    for f in folders:
        data = _index(f, lambda line: None)  # find() has said what does not read
        try:
            spec = next(iter(data["configurations"].values()))["spec"]
            text = (f"tasks {spec['tasks'].get('name', '?')} at {spec['settings']['segments']} segments, "
                    f"seed {data.get('seed')}")
        except (KeyError, StopIteration, AttributeError, TypeError):
            continue
        if text not in seen:
            seen.append(text)
    return "; ".join(seen) or "nothing readable"


def _candidates(folder: Path, entry: dict, sizes: tuple[int, int], label: str,
                say: Callable[[str], None]) -> list[Coarse]:
    """An archive's candidates of ``label`` that read, are of it and lie on one of ``sizes`` (the
    level, the final mesh); a damaged or foreign file is named in one line and left out (the archive
    is data of the repository: not moved)."""
    out = []
    for rel in entry.get("candidates", []):
        path = folder / rel
        try:
            unit, _ = read_unit(path)
        except (DamagedUnit, FileNotFoundError) as e:
            say(f"archive {_name(folder)}: candidate {rel}: {getattr(e, 'reason', 'missing')}; not used")
            continue
        if unit.label != label or unit.last.segments not in sizes:
            say(f"archive {_name(folder)}: candidate {rel} is of config {unit.label} on {unit.last.segments} "
                f"segments, not of config {label} on {' or '.join(map(str, sizes))}; not used")
            continue
        out.append(unit)
    return out


def find(spec: RunSpec, folders: Sequence[Path], say: Callable[[str], None]) -> Match | None:
    """The archives that cover ``spec``'s configuration (no candidate read yet); None where none does."""
    key, label = archive_key(spec), spec.config.label
    entries, levels, starts, marks = [], set(), 0, []
    for folder in folders:
        data = _index(folder, say)
        entry = (data or {}).get("configurations", {}).get(label)
        if not isinstance(entry, dict) or entry.get("archive_key") != key:
            continue
        try:
            level, breadth = int(data["level"]), int(entry.get("starts", 0))
        except (KeyError, TypeError, ValueError):
            say(f"archive {folder}: its archive.json lacks the level or the starts; not used")
            continue
        levels.add(level)
        starts += breadth
        entries.append((folder, data, entry))
        marks.append([_name(folder), entry.get("refined_key"), entry.get("candidates"), data.get("written")])
    if len(levels) > 1:
        say(f"config {label}: the archives that cover it rank on different levels {sorted(levels)}; not used")
    if len(levels) != 1:
        return None
    return Match(label, levels.pop(), spec.mesh[-1], entries, "archive:" + digest(marks), starts)


def _carry(slots: list[Slot], matches: dict[int, Match], pool, contexts: Contexts,
           say: Callable[[str], None]) -> dict[int, Coarse]:
    """Each slot's paper start (its one coarse optimum) carried to its archive's level."""
    mine = {i: sl.starts[:1] for i, sl in enumerate(slots)}
    out = carry(slots, mine, lambda i: matches[i].level, MIDDLE_ITER, pool, contexts, say,
                "paper start(s) carried to the archive's level")
    return {i: c[0] for i, c in out.items()}


def _warm(slots: list[Slot], matches: dict[int, Match], paper: dict[int, Coarse], pool, contexts: Contexts,
          say: Callable[[str], None], ahead: Ahead | None = None) -> dict[int, object]:
    """The slots whose archive ships its search's final result, and whose paper start did not beat
    the archive on the level: that result solved again on the final mesh (``resolve_job``; by
    ``ahead`` where it ran ahead) and verified. Those that pass, by slot index; the others go to
    ``refine_chosen``."""
    keep = [i for i in range(len(slots)) if matches[i].final is not None and not _paper_wins(matches[i], paper[i])]
    early = ahead.results() if ahead is not None else None
    if early is not None:
        done = {i: early[i] for i in keep}
    else:
        todo = [ResolveJob(contexts(slots[i].spec), matches[i].final, []) for i in keep]
        if not todo:
            return {}
        say(f"archive: {len(todo)} final result(s) of the archive solved again on the final mesh")
        done = dict(zip(keep, resolve_all(todo, pool, say), strict=True))
    out = {}
    for i, ds in done.items():
        if passed(ds):
            out[i] = ds
        else:
            say(f"config {slots[i].label}: the archive's final result did not solve again and verify "
                f"({ds.attrs['status']}); refined from its candidates instead")
    return out


def _paper_wins(m: Match, paper: Coarse) -> bool:
    """Whether the paper's own start ended lower on the level than the archive's search took it
    (its record of start 0 there; by more than ``distinct_optima``'s tolerance): then this code finds
    more than the search behind the archive did, and the archive may be worse. The level does not
    rank the final mesh's optima, so the paper start is compared with its own record there, not with
    the candidates (those are the best on the final mesh). Without a record, with the candidates."""
    ref = m.paper_level() if m.paper_level() is not None else \
        min((c.last.objective for c in m.candidates if c.last.success), default=float("inf"))
    return paper.last.success and paper.last.objective < ref - 1e-4 * abs(ref)


def rebuild_step(slots: list[Slot], matches: dict[int, Match], pool, contexts: Contexts,
                 say: Callable[[str], None], ahead: Ahead | None = None) -> None:
    """The slots covered by an archive (``matches``, by slot index; each slot holds the paper's own
    coarse optimum, start 0): the paper start carried to the archive's level, then the archive's final
    result solved again on the final mesh where it ships one and the paper start does not beat it
    (``_warm``; ``ahead``: the re-solves started before the paper's starts), else the best on the level
    of the paper start and the archive's candidates refined
    (its runner-up where it fails); verified and written with its source, one line per configuration
    saying where its optimum came from."""
    if not slots:
        return
    paper = _carry(slots, matches, pool, contexts, say)
    for i, sl in enumerate(slots):
        sl.starts.extend(matches[i].candidates)
    results = _warm(slots, matches, paper, pool, contexts, say, ahead)
    chosen, middle = {}, {}
    for i in (i for i in range(len(slots)) if i not in results):
        m = matches[i]  # the candidates in the final mesh's order; the paper start first only where it won
        order = [paper[i], *m.candidates] if _paper_wins(m, paper[i]) else [*m.candidates, paper[i]]
        chosen[i] = order[:REFINE_MAX]
        middle[i] = {c.index: c.last.objective for c in chosen[i]}
    results.update(refine_chosen(slots, chosen, middle, pool, contexts, say))
    for i, ds in sorted(results.items()):
        _write(slots[i], matches[i], paper[i], ds, say)


def _write(sl: Slot, m: Match, paper: Coarse, ds, say: Callable[[str], None]) -> None:
    """A rebuilt result written with its source, why (``optimum_reason``), the archive's start
    records and this run's cost."""
    index = int(ds.attrs["candidate"])
    searched = sum(r["wall_s"] for r in start_records(sl.starts, {}, -1, sl.spec.config.muscles))
    paid = sum(st.wall_s + st.build_s for st in paper.stages)  # the paper start's solves, this run
    ds.attrs["total_s"] = float(ds.attrs["total_s"]) - searched + paid  # this run's cost, not the archive's
    own = start_records(sl.starts[:1], {}, -1, sl.spec.config.muscles)[0]  # its first mesh's figures
    own.update(kind="paper (this run)", middle_objective=paper.last.objective,
               levels={str(c.last.segments): {"objective": c.last.objective, "converged": c.last.success}
                       for c in (sl.starts[0], paper)})
    line, reason = _origin_line(m, paper, ds, index)
    ds.attrs.update({SOURCE_ATTR: m.source, "optimum_origin": m.origin.get(index, "the paper's own start"),
                     "optimum_reason": reason, "starts": json.dumps(m.records(index, ds, own)),
                     "search_archives": json.dumps(m.summaries())})
    sl.group.folder.write(ds)
    say(line)


def _origin_line(m: Match, paper: Coarse, ds, index: int) -> tuple[str, str]:
    """Where a configuration's optimum came from, whether the archive held up against the paper's
    start: the progress line, and the reason in a few words (the search chapter's)."""
    state = "converged" if ds.attrs["converged"] else "NOT CONVERGED"
    stages = ds.attrs["stages"]
    stages = json.loads(stages) if isinstance(stages, str) else stages
    final = f"{result_objective(ds):.6g} on {stages[-1]['segments']} segments, {state}"
    own = f"{paper.last.objective:.6g}" + ("" if paper.last.success else " (not converged)")
    ref = m.paper_level()
    if index == 0:
        if _paper_wins(m, paper):
            reason = (f"it ended lower on the level ({paper.last.objective:.6g}) than the archive's search took the "
                      f"same start ({ref:.6g}): the archive may be worse here" if ref is not None else
                      "it ended lower on the level than the archive's candidates: the archive may be worse here")
        else:
            reason = "the archive's final result and candidates did not solve again, converge and verify"
        return f"config {m.label}: optimum from the paper's own start ({own} on {m.level} segments): {reason}; " \
               f"refined: {final}", reason
    resolved = stages[-1]["segments"] == stages[0]["segments"]
    how = "its final result solved again" if resolved else "refined from the level"
    level = next((c.last.objective for c in m.candidates if c.index == index), None)
    on_level = "" if level is None else f"{level:.6g} on {m.level} segments; "
    check = "" if ref is None else f", {ref:.6g} in the archive"
    reason = ("the archive's final result, solved again on the final mesh" if resolved else
              "refined from the archive's candidate on the level" + ("" if m.final is None else
                                                                      " (its final result did not solve again)"))
    return (f"config {m.label}: optimum from the archive, {m.origin[index]} of {m.starts} starts ({on_level}the "
            f"paper's own start: {own} on {m.level}{check}); {how}: {final}"), reason
