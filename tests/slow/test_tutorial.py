"""The tutorial (docs/tutorial.ipynb) runs top to bottom in a Jupyter kernel and
shows what its prose says it shows: the run's status and exponent table, the
space-time map as a PNG, the animation as a GIF, the sweep's fitted slope.

It is executed as a reader would run it, through nbclient, on a 300-grain
chain (``GRANCHAIN_TUTORIAL_GRAINS``), in a working folder of its own. The
kernel is this interpreter: a ``python3`` kernel spec written into the test's
folder and put first on ``JUPYTER_PATH`` runs ``sys.executable -m
ipykernel_launcher``, so a fresh virtualenv needs no kernel installed and no
other Python's kernel is picked up. The notebook is stored without outputs.
"""

import json
import re
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "docs" / "tutorial.ipynb"
SCENES = ROOT / "docs" / "scenes"
GRAINS = 300
BUDGET_S = 60        # the issue asks that the tutorial run in under a minute
QUANTITIES = ("velocity", "displacement", "speed", "rise_time", "width")


def this_python_kernel(folder: Path) -> Path:
    """A Jupyter data folder whose ``python3`` kernel is this interpreter."""
    spec = folder / "kernels" / "python3"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (granchain's tests)", "language": "python"}))
    return folder


def cell_with(nb, text: str):
    """The one code cell whose source holds ``text``."""
    found = [c for c in nb.cells if c.cell_type == "code" and text in c.source]
    assert len(found) == 1, f"{len(found)} code cells hold {text!r}"
    return found[0]


def mimetypes(cell) -> set:
    return {m for o in cell.outputs if o.output_type in ("display_data", "execute_result")
            for m in o.get("data", {})}


def stdout(cell) -> str:
    return "".join(o.text for o in cell.outputs
                   if o.output_type == "stream" and o.name == "stdout")


def test_the_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    assert nb.cells[0].cell_type == "markdown"
    first = next(c for c in nb.cells if c.cell_type == "code")
    assert first.source.startswith("import granchain")
    assert "GRANCHAIN_TUTORIAL_GRAINS" in first.source and "tempfile.mkdtemp" in first.source
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


def test_the_tutorial_runs_and_shows_its_outputs(tmp_path, monkeypatch):
    monkeypatch.setenv("JUPYTER_PATH", str(this_python_kernel(tmp_path / "jupyter")))
    monkeypatch.setenv("GRANCHAIN_TUTORIAL_GRAINS", str(GRAINS))
    monkeypatch.setenv("GRANCHAIN_TUTORIAL_SCENES", str(SCENES))
    work = tmp_path / "work"
    (tmp_path / "tmp").mkdir()
    work.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))    # the notebook's mkdtemp lands here

    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(nb, timeout=BUDGET_S, kernel_name="python3",
                            resources={"metadata": {"path": str(work)}})
    start = time.perf_counter()
    client.execute()                 # raises CellExecutionError if any cell raises
    wall = time.perf_counter() - start

    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert errors == []
    first = stdout(next(c for c in nb.cells if c.cell_type == "code"))
    assert f"{GRAINS} grains" in first and str(tmp_path / "tmp") in first

    run = stdout(cell_with(nb, "granchain.run(scene, out=out, animate=True)"))
    assert "status: ok" in run and "cross-check: passed" in run, run

    table = stdout(cell_with(nb, "rec.theory_weak.items()"))
    lines = table.splitlines()
    assert lines[0].split()[:5] == ["quantity", "fitted", "stderr", "system.", "theory"], table
    rows = {line.split()[0]: [float(x) for x in line.split()[1:5]] for line in lines[1:]}
    assert set(rows) == set(QUANTITIES), table
    assert rows["velocity"][3] == -0.25 and abs(rows["velocity"][0] + 0.25) < 0.05, table

    assert "image/png" in mimetypes(cell_with(nb, "granchain.space_time(out)"))
    assert "image/gif" in mimetypes(cell_with(nb, 'out / "animation.gif"'))

    beads = stdout(cell_with(nb, "granchain.scene_file(steel_file"))
    assert "status: ok; cross-check: passed" in beads and "pulse_speed" in beads, beads

    sweep = cell_with(nb, "np.polyfit(np.log(v), np.log(speed), 1)")
    assert "image/png" in mimetypes(sweep)
    slope = float(re.search(r"d ln v = ([0-9.]+)", stdout(sweep)).group(1))
    assert abs(slope - 0.2) < 0.005, stdout(sweep)      # Nesterenko's V ~ v^(1/5)

    assert "same record as the run returned: True" in stdout(cell_with(nb, "granchain.load(out)"))
    frames = stdout(cell_with(nb, "granchain.frames(out)"))
    count = int(re.search(rf"(\d+) frames of {GRAINS} grains", frames).group(1))
    assert abs(count - 60) <= 2, frames      # trajectory=60: the stride nearest 60 frames
    exported = stdout(cell_with(nb, '"extxyz"'))
    assert "bit for bit: True" in exported or "ASE is not installed" in exported, exported

    # the issue asks for a tutorial that runs in under a minute (kernel start included)
    assert wall < BUDGET_S, f"the tutorial took {wall:.1f} s"
