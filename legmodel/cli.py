"""Command line: ``python -m legmodel info | reproduce | search | bias | fit-tasks | landscape | book | notebook |
exercises``."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Callable
from pathlib import Path

from .model.configurations import CONFIGURATIONS, ConfigurationError, configuration
from .model.params import ActuatorParams, LegParams, ParameterError

__all__ = ["main"]

_UNITS = {
    "l1": "m", "l2": "m", "l3": "m", "x_toe": "m", "x_heel": "m",
    "m0": "kg", "m1": "kg", "m2": "kg", "m3": "kg", "m4": "kg",
    "J1": "kg m^2", "J2": "kg m^2", "J3": "kg m^2", "J4": "kg m^2",
    "q_min": "rad", "q_max": "rad", "d_joint": "N m s/rad", "g": "m/s^2",
    "sea_n": "-", "sea_k": "N m/rad", "d_m": "N m s/rad", "k_min": "N/m", "k_max": "N/m",
    "n_min": "rad/m", "n_max": "rad/m",
}


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple) and all(isinstance(v, float) for v in value):
        return "(" + ", ".join(f"{v:.4g}" for v in value) + ")"
    return str(value)


def info(config: int | None) -> str:
    """A newcomer's first look: parameters with units and the configurations' actuators."""
    leg, act = LegParams(), ActuatorParams()
    out = ["legmodel: a planar 3-DoF leg (ankle, knee, hip) carrying a load, driven by SEAs and",
           "muscle-like actuators whose stiffness k and transmission n are co-designed.", "",
           "Leg (Table I; the reproduction notes list what the paper leaves open)"]
    for f in dataclasses.fields(leg):
        out.append(f"  {f.name:8s} = {_fmt(getattr(leg, f.name)):28s} [{_UNITS.get(f.name, '')}]")
    out.append("Actuators (Section IV-A; motor data from the maxon catalogue)")
    for f in dataclasses.fields(act):
        if f.name in ("radii", "sea_motor", "ma_motor"):
            continue
        out.append(f"  {f.name:8s} = {_fmt(getattr(act, f.name)):28s} [{_UNITS.get(f.name, '')}]")
    for label, m in (("SEA motor", act.sea_motor), ("MA motor", act.ma_motor)):
        out.append(f"  {label}: {m.name}: I_m = {m.inertia:.3g} kg m^2, k_t = {m.torque_constant * 1e3:.3g}"
                   f" mN m/A, R = {m.resistance:.3g} Ohm, R/k_t^2 = {m.loss_coefficient:.4g} W/(N m)^2")
    out.append("")
    chosen = CONFIGURATIONS if config is None else (configuration(config),)
    for c in chosen:
        out.append(str(c))
    return "\n".join(out)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m legmodel", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_info = sub.add_parser("info", help="parameters, units and the configurations' actuators")
    p_info.add_argument("--config", type=str, default=None, help="one configuration (number, name or JSON file)")
    from . import commands  # the solve commands, imported only when a command line is parsed

    commands.add_commands(sub)
    return parser


def _kept(args: argparse.Namespace, since: float) -> Callable[[str], str]:
    """The line of a run stopped by a signal: the result files its folder holds, those this run
    wrote, and whether an unfinished write is left (results are written whole, then renamed)."""

    def line(word: str) -> str:
        if args.command == "notebook":
            return f"{word}: the executed copy of {args.name} is incomplete (papermill writes it as it runs)"
        if args.command == "search":
            units = Path(args.out) / "archive" / "units"
            n = sum(1 for _ in units.rglob("*.nc")) if units.is_dir() else 0
            return f"{word}: {n} unit file(s) of the search kept in {units}; the same command resumes from them"
        folder = getattr(args, "out", None) if args.command == "reproduce" else None
        if folder is None:
            return f"{word}: every result finished is kept (each written whole; a rerun resumes from them)"
        path = Path(folder)
        files = sorted(path.glob("config-*.nc")) if path.is_dir() else []
        new = [f.name for f in files if f.stat().st_mtime >= since]
        partial = sorted(f.name for f in path.glob(".*.tmp")) if path.is_dir() else []
        kept = f"kept {', '.join(f.name for f in files)} in {folder}" if files else f"no result file in {folder} yet"
        by_run = f" ({', '.join(new) if new else 'none'} written by this run)" if files else ""
        return (f"{word}: {kept}{by_run}"
                + ("; an unfinished write left " + ", ".join(partial) if partial else "; nothing partial written"))

    return line


def main(argv: list[str] | None = None) -> int:
    from .runtime import SchedulerUnreachable, stopping

    args = _parser().parse_args(argv)
    try:
        if args.command == "info":
            print(info(args.config))
            return 0
        with stopping(_kept(args, time.time())):
            return args.run(args)
    except (ConfigurationError, ParameterError, ValueError, SchedulerUnreachable) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
