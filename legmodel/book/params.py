"""The book's parameter sets: their defaults, run specifications and results folder, the
reproduction-notes variants, and the ``Setting`` every study of the registry is computed for."""

from __future__ import annotations

from pathlib import Path

from ..studies.protocol import Setting

__all__ = ["ROOT", "defaults", "specs", "results_dir", "VARIANT_CONFIGS", "variants", "sweep_mesh", "setting_for"]

#: The clone the book is built in (``legmodel/book/`` is two folders below it).
ROOT = Path(__file__).resolve().parents[2]


def defaults(quick: bool = False) -> dict:
    """Notebook parameters of the book build (``quick``: small sizes for tests).

    ``overrides`` sets any parameter of the run specification, ``{"actuators.sea_k": 800}``
    (``spec.RunSpec.override``).
    """
    if quick:
        return {"configs": [0, 1, 2, 3, 4], "tasks": "short", "segments": 10, "t_max": 9.0, "w_time": 1.0,
                "w_zmp": 1.0, "w_delta_ma": 1.0, "results": str(ROOT / "cache" / "quick"), "quick": True,
                "overrides": {}}
    return {"configs": [0, 1, 2, 3, 4], "tasks": "paper", "segments": 50, "t_max": 30.0, "w_time": 1.0,
            "w_zmp": 1.0, "w_delta_ma": 1.0, "results": str(ROOT / "cache" / "paper"), "quick": False,
            "overrides": {}}


def specs(params: dict, configs: list | None = None, tasks: str | None = None, **changes: object) -> list:
    """The run specifications of a parameter set (``changes``: ``leg=...``, ``method=...``)."""
    from ..model.params import ProblemSettings, Weights
    from ..search.driver import specs_for

    weights = Weights(**{k: params[k] for k in ("w_time", "w_zmp", "w_delta_ma")})
    settings = ProblemSettings(segments=params["segments"], T_max=params["t_max"])
    return specs_for(params["configs"] if configs is None else configs, tasks or params["tasks"], weights, settings,
                     overrides=params.get("overrides") or None, **changes)


def results_dir(params: dict) -> Path:
    """The folder for one parameter set (a hash of its specification without the configuration):
    runs with other weights never overwrite the book's."""
    from ..model.spec import digest

    spec = specs(params, configs=[0])[0].to_dict()
    spec.pop("config")
    tag = digest(spec)[:8]
    return Path(params["results"]) / f"{Path(str(params['tasks'])).stem}-{params['segments']}-{tag}"


#: Configurations of the reproduction-notes variants.
VARIANT_CONFIGS = (0, 2)


def variants(params: dict, out: Path) -> dict[str, dict]:
    """The reproduction-notes variants: their specifications and folders, the reference first."""
    from ..model.params import LegParams, Method

    checked = [c for c in VARIANT_CONFIGS if c in params["configs"]]
    tasks = params["tasks"]
    alt = "alt" if tasks == "paper" else "short-alt"
    return {
        "this book's choices": {"specs": specs(params, checked), "out": out},
        "J4 = 0.25 kg m^2": {"specs": specs(params, checked, leg=LegParams(J4=0.25)), "out": out / "variant-J4"},
        "multibody ZMP": {"specs": specs(params, checked, method=Method(zmp="multibody")), "out": out / "variant-zmp"},
        "alternative waypoints": {"specs": specs(params, checked, tasks=alt), "out": out / "variant-tasks"},
    }


def sweep_mesh(params: dict) -> int:
    """Segments per task of the slider sweep and the studies: ``sweep_segments`` if given, else 10 at paper size."""
    from ..studies.sweep import sweep_segments

    return params.get("sweep_segments") or sweep_segments(params["segments"])


def setting_for(params: dict, with_variants: bool = False) -> Setting:
    """What the studies of a parameter set are computed for (``with_variants``: the search also
    solves the reproduction-notes variants); the variants are none where neither of
    ``VARIANT_CONFIGS`` is shown."""
    out = results_dir(params)
    shown = any(c in params["configs"] for c in VARIANT_CONFIGS)
    return Setting(params=dict(params), folder=out, specs=tuple(specs(params)), baseline=specs(params, configs=[0])[0],
                   mesh=sweep_mesh(params), variants=variants(params, out) if shown else {},
                   with_variants=with_variants)
