import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
# compiled derivatives kept in the clone (as the Makefile does), never in the home folder
os.environ.setdefault("LEGMODEL_COMPILED", str(Path(__file__).resolve().parent.parent / "cache" / "compiled"))
