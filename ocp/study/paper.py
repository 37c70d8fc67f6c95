"""The paper's design study: its grid (Sec. 2.4), its published tables (appendix Tables 2-9) and
the cases of its figures. Plain data and look-ups, no I/O.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable, Sequence
from typing import Protocol

PAPER_GEARS = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25)  # gear ratios i_r, Sec. 2.4
PAPER_LEVEL_SPEEDS = (0.5, 1.0, 1.5)  # m/s, level ground (Tables 2-4, 6-8)
PAPER_SLOPES = ((0.5, 4.0),)  # (m/s, deg) uphill (Tables 5, 9)
FIG3_CASE = ("B2", 1.75, 1.0)  # Fig. 3: configuration, gear, speed [m/s], level ground
FIG_GEAR, FIG_SPEED = 1.0, 1.0  # Figs. 5-7: i_r = 1, 1.0 m/s, level ground

# (speed m/s, slope deg) -> (objective table, duty-cycle table) numbers of the paper's appendix
PAPER_CONDITIONS = {(0.5, 0.0): ("2", "6"), (1.0, 0.0): ("3", "7"), (1.5, 0.0): ("4", "8"),
                    (0.5, 4.0): ("5", "9")}
# Paper Tables 2-9 (appendix), rows A0, B1-B3, C1-C3, columns PAPER_GEARS; None = NA (no convergence).
PAPER = {
    "2": {
        "A0": (0.00407, 0.00302, 0.00292, 0.00313, 0.00349, 0.00393, 0.00442, 0.00495),
        "B1": (0.00374, 0.00222, 0.00185, 0.00179, 0.00188, 0.00205, 0.00228, 0.00255),
        "B2": (0.00352, 0.00204, 0.00168, 0.00161, 0.00168, 0.00182, 0.00202, 0.00225),
        "B3": (0.00604, 0.00342, 0.00270, 0.00250, 0.00251, 0.00262, 0.00281, 0.00304),
        "C1": (0.00528, 0.00411, 0.00402, 0.00412, 0.00439, 0.00473, 0.00511, 0.00552),
        "C2": (0.00454, 0.00318, 0.00294, 0.00304, 0.00328, 0.00361, 0.00400, 0.00444),
        "C3": (0.00735, 0.00494, 0.00436, 0.00429, 0.00443, 0.00469, 0.00502, 0.00558),
    },
    "3": {
        "A0": (None, 0.00612, 0.00476, 0.00434, 0.00427, 0.00438, 0.00460, 0.00488),
        "B1": (None, 0.00568, 0.00383, 0.00313, 0.00285, 0.00275, 0.00277, 0.00286),
        "B2": (None, 0.00526, 0.00351, 0.00283, 0.00256, 0.00246, 0.00246, 0.00253),
        "B3": (None, 0.00831, 0.00551, 0.00430, 0.00375, 0.00350, 0.00340, 0.00340),
        "C1": (None, 0.00654, 0.00517, 0.00473, 0.00484, 0.00483, 0.00493, 0.00511),
        "C2": (None, 0.00593, 0.00435, 0.00378, 0.00359, 0.00359, 0.00369, 0.00386),
        "C3": (None, 0.00881, 0.00635, 0.00530, 0.00485, 0.00469, 0.00468, 0.00476),
    },
    "4": {
        "A0": (None, None, 0.00734, 0.00605, 0.00550, 0.00529, 0.00527, 0.00537),
        "B1": (None, None, 0.00667, 0.00497, 0.00415, 0.00374, 0.00354, 0.00347),
        "B2": (None, None, 0.00613, 0.00454, 0.00376, 0.00336, 0.00317, 0.00308),
        "B3": (None, None, 0.00922, 0.00690, 0.00557, 0.00485, 0.00444, 0.00421),
        "C1": (None, None, 0.00729, 0.00604, 0.00548, 0.00527, 0.00551, 0.00549),
        "C2": (None, None, 0.00666, 0.00523, 0.00456, 0.00424, 0.00412, 0.00411),
        "C3": (None, None, 0.00945, 0.00740, 0.00626, 0.00565, 0.00532, 0.00517),
    },
    "5": {
        "A0": (0.0322, 0.0318, 0.0350, 0.0396, 0.0451, 0.0511, 0.0576, 0.0645),
        "B1": (0.0255, 0.0218, 0.0228, 0.0256, 0.0289, 0.0327, 0.0367, 0.0411),
        "B2": (0.0236, 0.0196, 0.0201, 0.0225, 0.0258, 0.0299, 0.0331, 0.0369),
        "B3": (0.0332, 0.0255, 0.0247, 0.0263, 0.0285, 0.0312, 0.0343, 0.0376),
        "C1": (0.0345, 0.0334, 0.0339, 0.0366, 0.0402, 0.0445, 0.0492, 0.0542),
        "C2": (0.0288, 0.0254, 0.0269, 0.0303, 0.0345, 0.0385, 0.0426, 0.0469),
        "C3": (0.0369, 0.0299, 0.0297, 0.0319, 0.0354, 0.0397, 0.0447, 0.0469),
    },
    "6": {
        "A0": (0.179, 0.291, 0.390, 0.472, 0.534, 0.566, 0.596, 0.620),
        "B1": (0.135, 0.225, 0.312, 0.390, 0.458, 0.516, 0.565, 0.607),
        "B2": (0.129, 0.213, 0.295, 0.371, 0.437, 0.494, 0.544, 0.586),
        "B3": (0.100, 0.170, 0.243, 0.313, 0.377, 0.434, 0.485, 0.530),
        "C1": (0.173, 0.282, 0.298, 0.366, 0.422, 0.461, 0.488, 0.516),
        "C2": (0.127, 0.210, 0.292, 0.367, 0.433, 0.492, 0.541, 0.585),
        "C3": (0.094, 0.162, 0.231, 0.299, 0.362, 0.419, 0.470, 0.448),
    },
    "7": {
        "A0": (None, 0.142, 0.212, 0.280, 0.343, 0.400, 0.451, 0.482),
        "B1": (None, 0.096, 0.150, 0.206, 0.261, 0.313, 0.362, 0.407),
        "B2": (None, 0.088, 0.139, 0.191, 0.243, 0.294, 0.341, 0.385),
        "B3": (None, 0.062, 0.108, 0.153, 0.199, 0.244, 0.288, 0.329),
        "C1": (None, 0.119, 0.191, 0.260, 0.253, 0.300, 0.343, 0.380),
        "C2": (None, 0.085, 0.135, 0.186, 0.238, 0.289, 0.336, 0.381),
        "C3": (None, 0.061, 0.101, 0.146, 0.190, 0.234, 0.277, 0.318),
    },
    "8": {
        "A0": (None, None, 0.136, 0.190, 0.242, 0.292, 0.339, 0.383),
        "B1": (None, None, 0.087, 0.129, 0.170, 0.212, 0.254, 0.294),
        "B2": (None, None, 0.078, 0.118, 0.157, 0.196, 0.235, 0.274),
        "B3": (None, None, 0.052, 0.088, 0.124, 0.159, 0.194, 0.228),
        "C1": (None, None, 0.110, 0.163, 0.218, 0.269, 0.249, 0.285),
        "C2": (None, None, 0.077, 0.113, 0.152, 0.191, 0.231, 0.269),
        "C3": (None, None, 0.052, 0.085, 0.119, 0.152, 0.186, 0.220),
    },
    "9": {
        "A0": (0.334, 0.443, 0.516, 0.566, 0.602, 0.630, 0.652, 0.670),
        "B1": (0.276, 0.397, 0.497, 0.551, 0.586, 0.614, 0.636, 0.651),
        "B2": (0.267, 0.381, 0.477, 0.555, 0.619, 0.670, 0.621, 0.638),
        "B3": (0.232, 0.338, 0.432, 0.496, 0.525, 0.556, 0.584, 0.608),
        "C1": (0.371, 0.499, 0.449, 0.499, 0.541, 0.576, 0.602, 0.624),
        "C2": (0.278, 0.392, 0.488, 0.560, 0.607, 0.579, 0.600, 0.620),
        "C3": (0.231, 0.333, 0.426, 0.504, 0.570, 0.624, 0.669, 0.588),
    },
}
# B2's optimal gear per condition as the paper's Sec. 3 states it (text, not a table cell)
PAPER_BEST_GEAR_B2 = {(0.5, 0.0): "1.25", (1.0, 0.0): "1.75", (1.5, 0.0): "2.25", (0.5, 4.0): "0.75-1.0"}


class _Condition(Protocol):
    speed: float
    slope_deg: float


def cond_key(cond: _Condition) -> tuple[float, float]:
    """(speed m/s, slope deg) of a condition, rounded: the key of the paper's tables."""
    return (round(cond.speed, 6), round(cond.slope_deg, 6))


def _table(quantity: str, cond: _Condition) -> str | None:
    tables = PAPER_CONDITIONS.get(cond_key(cond))
    if tables is None:
        return None
    return tables[0] if quantity == "objective" else tables[1]


def layout(configs: Iterable[str], gears: Sequence[float],
           text: Callable[[str, float], str]) -> tuple[list[str], list[list[str]]]:
    """The layout of the paper's Tables 2-9: header (``Configuration``, one column per gear
    ratio) and one row per configuration, each cell ``text(config, gear)``."""
    header = ["Configuration"] + [f"ir={g:g}" for g in gears]
    return header, [[c] + [text(c, g) for g in gears] for c in configs]


def csv_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """CSV text of a table in that layout (one line per row, ``\\n`` line ends)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([header, *rows])
    return buf.getvalue()


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """Markdown lines of a table in that layout (numbers right-aligned)."""
    return (["| " + " | ".join(header) + " |", "| --- " + "| ---: " * (len(header) - 1) + "|"]
            + ["| " + " | ".join(r) + " |" for r in rows])


def paper_value(quantity: str, cond: _Condition, config: str, gear: float) -> float | None:
    """The paper's number of a cell (None if NA or not in the paper's grid)."""
    table = _table(quantity, cond)
    if table is None or config not in PAPER["2"]:
        return None
    gi = [k for k, g in enumerate(PAPER_GEARS) if abs(g - gear) < 1e-9]
    if not gi:
        return None
    return PAPER[table][config][gi[0]]


def table_number(quantity: str, cond: _Condition) -> str:
    """'Table N' of a quantity ("objective" or "duty_cycle") and condition, or '' if none."""
    table = _table(quantity, cond)
    return "" if table is None else f"Table {table}"


def paper_best_gear(config: str, cond: _Condition) -> float | None:
    """The gear of the paper's lowest objective in a condition (None if not in the paper)."""
    t = PAPER_CONDITIONS.get(cond_key(cond))
    ref = PAPER[t[0]].get(config) if t else None
    if not ref:
        return None
    return min((v, g) for v, g in zip(ref, PAPER_GEARS, strict=True) if v is not None)[1]
