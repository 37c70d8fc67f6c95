"""Every command with a table of bad inputs: exit status 2, exactly one line on stderr (the
command's own ``prog: error: ...``), no traceback, and nothing written: an earlier output (the
sentinel) keeps its bytes and the case's folder holds the same files as before.

The cases of one command run in one process (tests/bad_input_driver.py), so the Python start-up
of each command is paid once; each case fails before any solve, replay or OpenSim call, which
is itself part of what is checked (size bounds are tested by asking for more than the limit).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exuchair import DATA_DIR
from exuchair.fileio import load_npz, save_npz

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = DATA_DIR / "demo" / "result_B2_1.75_1.0.npz"
SENTINEL = b"an earlier output that must survive\n"

# command -> (target of tests/bad_input_driver.py, the prefix of its error lines)
COMMANDS = {
    "solve": ("ocp.solve", "python -m ocp.solve"),
    "replay": ("exuchair.replay", "python -m exuchair.replay"),
    "report": ("validation.report", "python -m validation.report"),
    "study": ("ocp.study", "python -m ocp.study"),
    "ema": ("exuchair.ema", "python -m exuchair.ema"),
    "demo": ("exuchair.demo", "python -m exuchair.demo"),
    "describe": ("exuchair.describe", "python -m exuchair.describe"),
    "osim": ("exuchair.musculoskeletal", "python -m exuchair.musculoskeletal"),
    "mesh": (str(ROOT / "benchmarks" / "mesh_study.py"), "python benchmarks/mesh_study.py"),
    "bench": (str(ROOT / "benchmarks" / "ocp_benchmark.py"), "python benchmarks/ocp_benchmark.py"),
    "causes": (str(ROOT / "benchmarks" / "paper_causes.py"), "python benchmarks/paper_causes.py"),
    "memory": (str(ROOT / "benchmarks" / "memory_bounds.py"), "python benchmarks/memory_bounds.py"),
    "pitch": ("validation.pitch", "python -m validation.pitch"),
    "loads": ("exuchair.loads", "python -m exuchair.loads"),
    "export": ("exuchair.export", "python -m exuchair.export"),
    "loadspass": ("ocp.study.loads", "python -m ocp.study.loads"),
    "factors": (str(ROOT / "benchmarks" / "paper_factors.py"), "python benchmarks/paper_factors.py"),
    "published": (str(ROOT / "benchmarks" / "published_tables.py"), "python benchmarks/published_tables.py"),
    "warm": (str(ROOT / "benchmarks" / "warm_options.py"), "python benchmarks/warm_options.py"),
    "count": (str(ROOT / "benchmarks" / "instruction_count.py"), "python benchmarks/instruction_count.py"),
}
SOLVE = ["--config", "B2", "--gear", "1.75", "--speed", "1.0"]

# (command, arguments, text the error line must contain). Placeholders: {sentinel} an earlier
# output file, {dir} an existing folder, {gif_dir}/{png_dir} folders named like files, {missing}
# a folder that does not exist, {in}/NAME a prepared input (see ``inputs``).
CASES: list[tuple[str, list[str], str]] = [
    ("solve", SOLVE + ["--nodes", "100000", "-o", "{sentinel}"], "--nodes 100000 is too large: at most"),
    ("solve", SOLVE + ["--nodes", "4", "-o", "{sentinel}"], "--nodes must be >= 5"),
    ("solve", SOLVE + ["--params", "{in}/nodes_big.toml", "-o", "{sentinel}"], "bounds.nodes: need an"),
    ("solve", SOLVE + ["-o", "{dir}"], "-o {dir}: is a folder"),
    ("solve", SOLVE + ["-o", "{missing}/r.npz"], "the folder {missing} does not exist"),
    ("solve", SOLVE + ["--plot", "{png_dir}", "-o", "{sentinel}"], "--plot {png_dir}: is a folder"),
    ("solve", SOLVE + ["--plot", "fig.jpg", "-o", "{sentinel}"], "must end in .png"),
    ("solve", SOLVE + ["--plot", "{missing}/f.png", "-o", "{sentinel}"], "does not exist"),
    ("solve", SOLVE + ["--plot", "same.png", "-o", "same.png"], "the same path is given for two outputs"),
    ("solve", SOLVE + ["--ema", "{in}/garbage.npz", "-o", "{sentinel}"], "not a .npz archive"),
    ("solve", ["--config", "Z9", "--gear", "1", "--speed", "1", "-o", "{sentinel}"], "unknown configuration"),
    ("solve", ["--config", "B2", "--gear", "0", "--speed", "1", "-o", "{sentinel}"], "--gear must be > 0"),
    ("solve", SOLVE + ["--slope", "60", "-o", "{sentinel}"], "--slope"),
    ("replay", ["{in}/t2_negative.npz"], "t2 must exceed t1"),
    ("replay", ["{in}/gear_zero.npz"], "gear must be > 0"),
    ("replay", ["{in}/u_ago_5.npz"], "u_ago must lie in [0, 1]"),
    ("replay", ["{in}/config_z9.npz"], "config 'Z9' is not a known configuration"),
    ("replay", ["{in}/params_partial.npz"], "bad params_json (missing parameter"),
    ("replay", ["{in}/t1_off_grid.npz"], "t1 = "),
    ("replay", ["{in}/garbage.npz"], "not a .npz archive"),
    ("replay", ["{in}/none.npz"], "no such file"),
    ("replay", ["{in}/good.npz", "--cycles", "100000"], "--cycles 100000 of t2 = "),
    ("replay", ["{in}/good.npz", "--step", "1e-9"], "too large: at most"),
    ("replay", ["{in}/good.npz", "--step", "1"], "too coarse"),
    ("replay", ["{in}/good.npz", "--report", "{sentinel}"], "--report {sentinel}: exists and is not a"),
    ("replay", ["{in}/good.npz", "--report", "{sentinel}/sub"], "is not a folder"),
    ("replay", ["{in}/good.npz", "--params", "{in}/casters.toml"], "--params needs --pitch"),
    ("replay", ["{in}/good.npz", "--pitch", "--params", "{in}/gear.toml"], "only [pitch] values may change"),
    ("replay", ["{in}/good.npz", "--pitch", "--params", "{in}/caster_bad.toml"], "pitch.caster_stiffness"),
    ("replay", ["{in}/good.npz", "--pitch", "--report", "{sentinel}"], "--report {sentinel}: exists and"),
    ("pitch", ["--out", "{sentinel}"], "--out {sentinel}: exists and is not a folder"),
    ("pitch", ["--study", "{missing}", "--out", "new"], "no study index.json"),
    ("pitch", ["--workers", "0", "--out", "new"], "--workers must be in [1, 16]"),
    ("pitch", ["--max-shift", "5", "--out", "new"], "--max-shift must be in"),
    ("report", ["--results", "{in}/good.npz", "--out", "{sentinel}"], "--out {sentinel}: exists and is not"),
    ("report", ["--results", "{in}/good.npz", "{in}/t2_negative.npz", "--out", "new"], "t2 must exceed t1"),
    ("report", ["--nodes", "51,100000", "--out", "new"], "--nodes 100000 is too large"),
    ("report", ["--steps", "1e-9", "--out", "new"], "--steps 1e-09 s is too large"),
    ("report", ["--steps", "0", "--out", "new"], "values must be positive"),
    ("study", ["--grid", "{in}/grid_nodes.toml", "--out", "new"], "grid: nodes = 100000 is too large"),
    ("study", ["--grid", "{in}/grid_speed.toml", "--out", "new"], "speeds must be > 0"),
    ("study", ["--configs", "B2", "--workers", "1000", "--out", "new"], "--workers 1000 is too large"),
    ("study", ["--configs", "B2", "--workers", "0", "--out", "new"], "--workers must be >= 1"),
    ("study", ["--configs", "B2", "--max-iter", "1000000000", "--out", "new"], "--max-iter must lie in"),
    ("study", ["--configs", "B2", "--out", "{sentinel}"], "--out {sentinel}: exists and is not a folder"),
    ("study", ["--configs", "B2", "--out", "{sentinel}/sub"], "is not a folder"),
    ("study", ["--configs", "B2,X7", "--out", "new"], "unknown configuration"),
    ("ema", ["build", "--config", "B2", "-o", "{dir}"], "-o {dir}: is a folder"),
    ("ema", ["build", "--config", "B2", "-o", "{missing}/e.npz"], "does not exist"),
    ("ema", ["build", "--config", "B2", "--gamma-points", "100000", "-o", "{sentinel}"], "in [4, 201]"),
    ("ema", ["build", "--all", "--out-dir", "{sentinel}"], "--out-dir {sentinel}: exists and is not"),
    ("ema", ["plot", "{in}/ema.npz", "-o", "{missing}/p.png"], "does not exist"),
    ("ema", ["plot", "{in}/ema.npz", "-o", "p.jpg"], "must end in .png"),
    ("ema", ["plot", "{in}/garbage.npz", "-o", "p.png"], "not a .npz archive"),
    ("ema", ["isometric", "{in}/ema.npz", "-o", "{dir}"], "is a folder"),
    ("ema", ["compare", "{in}/ema.npz", "{in}/ema.npz", "-o", "{missing}/c.png"], "does not exist"),
    ("demo", ["-o", "{missing}/d.gif"], "the folder {missing} does not exist"),
    ("demo", ["-o", "{gif_dir}"], "is a folder"),
    ("demo", ["-o", "d.avi"], "must end in .gif or .mp4"),
    ("demo", ["--from", "{in}/t2_negative.npz", "-o", "{sentinel}.gif"], "t2 must exceed t1"),
    ("demo", ["--cycles", "21", "-o", "d.gif"], "--cycles must be in"),
    ("demo", ["--fps", "1000", "-o", "d.gif"], "--fps must be in"),
    ("demo", ["fourbar", "-o", "{missing}/f.png"], "does not exist"),
    ("demo", ["fourbar", "-o", "f.jpg"], "must end in .png"),
    ("describe", ["--points", "100000"], "--points 100000 is too large: at most 10000"),
    ("describe", ["--points", "1"], "--points must be >= 2"),
    ("describe", ["--config", "Z9"], "unknown configuration"),
    ("osim", ["-o", "{missing}/m.osim"], "does not exist"),
    ("osim", ["-o", "{dir}"], "is a folder"),
    ("mesh", ["-o", "{dir}"], "-o {dir}: is a folder"),
    ("mesh", ["-o", "{missing}/m.md"], "does not exist"),
    ("mesh", ["--nodes", "25", "100000", "-o", "{sentinel}.md"], "--nodes 100000 is too large"),
    ("bench", ["--nodes", "100000"], "--nodes 100000 is too large"),
    ("bench", ["--repeat", "0"], "--repeat must lie in"),
    ("bench", ["--config", "Z9"], "unknown configuration"),
    ("warm", ["--speed", "5"], "--speed must lie in [0.1, 1.5] m/s"),
    ("warm", ["--options", "[1]"], "--options must be a JSON object of 'ipopt.*' options"),
    ("warm", ["--options", "{{\"ipopt.tol\": "], "--options must be a JSON object, got"),  # {{: str.format
    ("warm", ["--options", "{{\"ipopt.tol\": true}}"], "--options values must be strings or numbers"),
    ("warm", ["--config", "Z9"], "--config must be one of"),
    ("warm", ["--rounds", "0"], "--rounds must lie in 1 .. "),
    ("count", ["--steps", "11"], "--steps must lie in 1 .. 10"),
    ("count", ["--gear", "nan"], "--gear must lie in [0.25, 4]"),
    ("count", ["--config", "Z9"], "--config must be one of"),
    ("count", ["--source", "{dir}"], "not an exuchair source tree"),
    ("causes", ["-o", "{dir}"], "-o {dir}: is a folder"),
    ("causes", ["-o", "{missing}/c.md"], "does not exist"),
    ("memory", ["-o", "{missing}/m.md"], "does not exist"),
    ("memory", ["-o", "m.txt"], "must end in .md"),
    ("ema", ["build", "--config", "B2", "--params", "{in}/nodes_big.toml", "-o", "{sentinel}"], "nodes"),
    ("ema", ["build", "--config", "B2", "--model", "{in}/none.osim", "-o", "{sentinel}"], "model"),
    ("ema", ["summary", "{in}/ema.npz", "--gamma-dot", "nan"], "--gamma-dot takes"),
    ("ema", ["summary", "{in}/garbage.npz"], "not a .npz archive"),
    ("osim", ["--params", "{in}/nodes_big.toml", "-o", "{sentinel}.osim"], "bounds.nodes"),
    ("loads", ["{in}/garbage.npz"], "not a .npz archive"),
    ("loads", ["{in}/none.npz"], "no such file"),
    ("loads", ["{in}/t2_negative.npz"], "t2 must exceed t1"),
    ("loads", ["{in}/not_das3.npz"], "not built from DAS3"),
    ("loads", ["{in}/good.npz", "--plot", "{png_dir}"], "--plot {png_dir}: is a folder"),
    ("loads", ["{in}/good.npz", "--plot", "f.jpg"], "must end in .png"),
    ("loads", ["{in}/good.npz", "--plot", "{missing}/f.png"], "does not exist"),
    ("export", ["{in}/good.npz"], "nothing to export: give --osim"),
    ("export", ["{in}/good.npz", "--osim", "-o", "{sentinel}"], "-o {sentinel}: exists and is not a folder"),
    ("export", ["{in}/good.npz", "--osim", "-o", "{sentinel}/sub"], "is not a folder"),
    ("export", ["{in}/not_das3.npz", "--osim", "-o", "new"], "not built from DAS3"),
    ("loadspass", ["--workers", "0", "--out", "new"], "--workers must be"),
    ("loadspass", ["--study", "{missing}", "--out", "new"], "no readable study index"),
    ("loadspass", ["--out", "{sentinel}"], "--out {sentinel}: exists and is not a folder"),
    ("factors", ["-o", "{dir}"], "-o {dir}: is a folder"),
    ("factors", ["-o", "{missing}/f.md"], "does not exist"),
    ("factors", ["-o", "f.txt"], "must end in .md"),
    ("factors", ["--authors-repo", "{missing}", "-o", "{sentinel}.md"], "no such file"),
    ("published", ["--repo", "{missing}", "--out", "new"], "no such file (is the folder a clone"),
    ("published", ["--repo", "{dir}", "--out", "{sentinel}"], "--out {sentinel}: exists and is not a folder"),
]
# What every --help says about outputs (README, "Outputs"): -o FILE in an existing folder,
# --out DIR created if missing.
HELP = {"solve": ["--help"], "replay": ["--help"], "report": ["--help"], "study": ["--help"],
        "ema": ["build", "--help"], "demo": ["--help"], "mesh": ["--help"], "causes": ["--help"],
        "loads": ["--help"], "export": ["--help"], "loadspass": ["--help"],
        "pitch": ["--help"], "factors": ["--help"], "published": ["--help"]}
HELP_SAYS = {"solve": ["in an existing folder"], "replay": ["created if missing"],
             "report": ["created if missing"], "study": ["created if missing"],
             "ema": ["in an existing", "created if missing"], "demo": ["in an existing folder"],
             "mesh": ["in an existing folder"], "causes": ["in an existing folder"],
             "loads": ["in an existing folder"], "export": ["created if missing"],
             "loadspass": ["created if missing"],
             "pitch": ["created if missing"], "factors": ["in an existing folder"],
             "published": ["created if missing"]}
CASES += [(cmd, args, "") for cmd, args in HELP.items()]
IDS = [f"{cmd}-{k}" for k, (cmd, _, _) in enumerate(CASES)]
HELP_IDS = IDS[-len(HELP):]
BAD_IDS = IDS[:-len(HELP)]


def _bad_results(folder: Path) -> None:
    """The shipped result with one field broken per file (and the good one)."""
    good = load_npz(SHIPPED)
    shutil.copy(SHIPPED, folder / "good.npz")
    params = json.loads(str(good["params_json"]))
    del params["lever"]["hand"]
    broken = {
        "t2_negative": {"t2": np.array(-1.0)},
        "gear_zero": {"gear": np.array(0.0)},
        "u_ago_5": {"u_ago": np.full_like(good["u_ago"], 5.0)},
        "config_z9": {"config": np.array("Z9")},
        "params_partial": {"params_json": np.array(json.dumps(params))},
        "t1_off_grid": {"t1": good["t1"] * 0.9},
        "not_das3": {"ema_source": np.array('{"model": "exuchair/data/upper_limb.osim"}')},
    }
    for name, change in broken.items():
        save_npz(folder / f"{name}.npz", {**good, **change})


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("inputs")
    _bad_results(folder)
    (folder / "garbage.npz").write_bytes(b"not a zip archive")
    shutil.copy(DATA_DIR / "ema_B2.npz", folder / "ema.npz")
    (folder / "nodes_big.toml").write_text("[bounds]\nnodes = 100000\n")
    (folder / "casters.toml").write_text("[pitch]\ncaster_x = 0.5\n")
    (folder / "gear.toml").write_text("[transmission]\ngear = 2.0\n")
    (folder / "caster_bad.toml").write_text("[pitch]\ncaster_stiffness = -1\n")
    (folder / "grid_nodes.toml").write_text('configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.3]\n'
                                            "nodes = 100000\n")
    (folder / "grid_speed.toml").write_text('configurations = ["B2"]\ngears = [1.0]\nspeeds = [-0.3]\n')
    return folder


def _tree(folder: Path) -> dict[str, bytes | None]:
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _prepare(case_dir: Path, inputs: Path) -> dict[str, str]:
    """A case's folder: the sentinel, an existing folder, folders named like files."""
    case_dir.mkdir()
    (case_dir / "earlier.npz").write_bytes(SENTINEL)
    for d in ("a_folder", "folder.gif", "folder.png"):
        (case_dir / d).mkdir()
    return {"sentinel": str(case_dir / "earlier.npz"), "dir": str(case_dir / "a_folder"),
            "gif_dir": str(case_dir / "folder.gif"), "png_dir": str(case_dir / "folder.png"),
            "missing": str(case_dir / "no_such_folder"), "in": str(inputs)}


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory, inputs) -> dict[str, dict]:
    """Every case run once, grouped by command: id -> status, stderr, files before and after."""
    work = tmp_path_factory.mktemp("cases")
    results: dict[str, dict] = {}
    for command, (target, _) in COMMANDS.items():
        batch = []
        for case_id, (cmd, args, needle) in zip(IDS, CASES, strict=True):
            if cmd != command:
                continue
            case_dir = work / case_id
            values = _prepare(case_dir, inputs)
            batch.append({"id": case_id, "cwd": str(case_dir), "args": [a.format(**values) for a in args]})
            results[case_id] = {"needle": needle.format(**values), "before": _tree(case_dir), "dir": case_dir}
        cases_file, results_file = work / f"{command}.json", work / f"{command}.out.json"
        cases_file.write_text(json.dumps(batch))
        subprocess.run([sys.executable, str(ROOT / "tests" / "bad_input_driver.py"), target, str(cases_file),
                        str(results_file)], check=True, timeout=600, cwd=ROOT)
        for r in json.loads(results_file.read_text()):
            o = results[r["id"]]
            o.update(status=r["status"], stdout=r["stdout"], stderr=r["stderr"], after=_tree(o["dir"]))
    return results


@pytest.mark.parametrize("case_id", BAD_IDS)
def test_bad_input_one_line_status_2_nothing_written(outcomes, case_id):
    o = outcomes[case_id]
    command = CASES[IDS.index(case_id)][0]
    prog = COMMANDS[command][1]
    lines = o["stderr"].strip().splitlines()
    assert "Traceback" not in o["stderr"], o["stderr"]
    assert o["status"] == 2, o["stderr"]
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: "), o["stderr"]
    assert o["needle"] in lines[0], lines[0]
    assert o["after"] == o["before"]  # the sentinel keeps its bytes; no file or folder appeared


@pytest.mark.parametrize("case_id", HELP_IDS)
def test_help_says_where_outputs_may_go(outcomes, case_id):
    o = outcomes[case_id]
    command = CASES[IDS.index(case_id)][0]
    text = " ".join(o["stdout"].split())  # argparse wraps lines
    assert o["status"] == 0 and o["stderr"] == "", o["stderr"]
    for phrase in HELP_SAYS[command]:
        assert phrase in text, (command, phrase)
