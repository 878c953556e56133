"""The paper's published numbers (Tables III and IV), for side-by-side comparison only.

Nothing in the package uses these as results: they are printed beside what we compute. Table III
also seeds the starting design of stage (b) (Fig. 5), as the paper itself did with literature values.
"""

from __future__ import annotations

#: Table III: co-designed (k [N/m], n [rad/m]) per configuration and muscle; None is n_max.
TABLE_III: dict[int, dict[str, tuple[float, float | None]]] = {
    1: {"SOL": (3610, 12860), "VAS": (4623, None)},
    2: {"GAS": (21570, 8940), "VAS": (5670, None)},
    3: {"GAS": (22400, 19700), "RF": (6470, 16200), "GMAX": (4050, None)},
    4: {"GAS": (30660, 5830), "RF": (6160, 12220), "HAM": (958, 2640)},
}

#: Table IV: energies [J], mean powers [W] and total time [s] per configuration.
TABLE_IV: dict[str, dict[int, float | None]] = {
    "E_SEA": {0: 1096, 1: 225, 2: 74, 3: 88, 4: 266},
    "E_MA": {0: None, 1: 20, 2: 41, 3: 65, 4: 142},
    "E_total": {0: 1096, 1: 245, 2: 115, 3: 154, 4: 409},
    "P_mean_SEA": {0: 138.3, 1: 11.1, 2: 3.3, 3: 3.6, 4: 19.0},
    "P_mean_MA": {0: None, 1: 0.7, 2: 1.3, 3: 1.9, 4: 4.0},
    "P_mean_total": {0: 138.3, 1: 11.8, 2: 4.6, 3: 5.5, 4: 23.0},
    "T_total": {0: 12.33, 1: 24.40, 2: 21.80, 3: 29.96, 4: 29.99},
}

#: Section IV-B: GAS's share of the muscles' mean power P_MA per configuration [%] (the paper gives
#: 99 % for SOL in config 1, and for config 3 RF's 64 % as the largest).
GAS_POWER_SHARE: dict[int, float] = {2: 99, 3: 36, 4: 74}
