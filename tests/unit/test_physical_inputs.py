"""Bad physical input: units, materials, scene files. Each is refused before
anything runs, with one line naming the option (or the file and field), exit
status 2, and nothing written."""

import textwrap
from pathlib import Path

import pytest

BEADS = ["--material", "steel", "--diameter", "8 mm", "--grains", "10"]


GOOD_SEGMENT = """
[[grains]]
count = 10
diameter = "8 mm"
material = "steel"
"""


FILES = {
    "bad_modulus.toml": """
        [steel]
        young_modulus = "-200 GPa"
        poisson = 0.3
        density = "7.8 g/cm^3"
        """,
    "bad_poisson.toml": """
        [rubberish]
        young_modulus = "2 GPa"
        poisson = 0.6
        density = "1.1 g/cm^3"
        """,
    "poisson_below.toml": """
        [[grains]]
        count = 10
        diameter = "8 mm"
        young_modulus = "200 GPa"
        poisson = -1.5
        density = "7.8 g/cm^3"
        """,
    "bare_diameter.toml": """
        [[grains]]
        count = 10
        diameter = 8
        material = "steel"
        """,
    "striker_no_unit.toml": GOOD_SEGMENT + """
        [striker]
        diameter = "10 mm"
        material = "steel"
        velocity = 0.5
        """,
    "unknown_field.toml": "stiffness = 3\n" + GOOD_SEGMENT,
    "wrong_floor.toml": GOOD_SEGMENT + """
        [floor]
        material = "cheese"
        """,
    "taper.toml": """
        [[grains]]
        count = 10
        diameter = "8 mm"
        material = "steel"
        taper = 1.5
        """,
    "not_toml.toml": "this is [not toml\n",
}


# (arguments, with F:name for a file above; words the line must hold)
CASES = [
    pytest.param([*BEADS[:2], "--diameter", "8 blorps", "--grains", "10"],
                 ["--diameter", "'8 blorps'", "unknown unit"], id="unknown-unit"),
    pytest.param([*BEADS[:2], "--diameter", "8 kg", "--grains", "10"],
                 ["--diameter", "'8 kg'", "expected a length"], id="wrong-dimension"),
    pytest.param([*BEADS, "--v-impulse", "0.5"], ["--v-impulse", "0.5", "needs a unit"],
                 id="bare-number-beside-units"),
    pytest.param([*BEADS, "--v-impulse", "0.5 m"], ["--v-impulse", "expected a velocity"],
                 id="velocity-in-metres"),
    pytest.param([*BEADS, "--gravity", "9.81 m/s"], ["--gravity", "expected a acceleration"],
                 id="gravity-as-a-speed"),
    pytest.param(["--material", "unobtainium", "--diameter", "8 mm", "--grains", "10"],
                 ["--material", "'unobtainium'", "expected one of"], id="unknown-material"),
    pytest.param([*BEADS, "--materials", "F:bad_modulus.toml"],
                 ["young_modulus", "modulus > 0"], id="negative-modulus"),
    pytest.param(["--material", "rubberish", "--diameter", "8 mm", "--grains", "10",
                  "--materials", "F:bad_poisson.toml"], ["poisson", "inside (-1, 0.5)"],
                 id="poisson-above-a-half"),
    pytest.param(["--scene", "F:poisson_below.toml"], ["poisson_below.toml", "inside (-1, 0.5)"],
                 id="poisson-below-minus-one"),
    pytest.param([*BEADS, "--mass", "2 g"], ["--mass", "give neither"], id="mass-beside-material"),
    pytest.param([*BEADS, "--p", "2"], ["--p", "p = 1.5"], id="p-beside-material"),
    pytest.param(["--diameter", "1 mm", "--v-impulse", "0.1 m/s"], ["--mass", "needs --mass"],
                 id="units-without-the-grain"),
    pytest.param(["--scene", "F:bare_diameter.toml"], ["bare_diameter.toml", "grains[1].diameter",
                                                       "needs a unit"], id="scene-bare-diameter"),
    pytest.param(["--scene", "F:striker_no_unit.toml"], ["striker.velocity", "needs a unit"],
                 id="scene-striker-without-unit"),
    pytest.param(["--scene", "F:unknown_field.toml"], ["stiffness", "unknown field"],
                 id="scene-unknown-field"),
    pytest.param(["--scene", "F:wrong_floor.toml"], ["floor.material", "'cheese'"],
                 id="scene-unknown-floor"),
    pytest.param(["--scene", "F:taper.toml"], ["taper", "fraction"], id="scene-taper"),
    pytest.param(["--scene", "F:not_toml.toml"], ["--scene", "not valid TOML"], id="scene-not-toml"),
    pytest.param(["--scene", "F:missing.toml"], ["--scene", "cannot be read"], id="scene-missing"),
    pytest.param(["--pair", "granular", "--grains", "10"], ["--pair", "beads of a material"],
                 id="granular-without-beads"),
    pytest.param(["--scene", "F:bare_diameter.toml", "--material", "brass"],
                 ["--material", "describes the beads"], id="scene-and-material"),
]


def tree(root: Path) -> dict:
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize("command", ["run", "deck"])
@pytest.mark.parametrize("args, words", CASES)
def test_bad_physical_input_is_one_line_exit_2_nothing_written(tmp_path, command, args, words,
                                                               granchain_cli, monkeypatch):
    for name, text in FILES.items():
        (tmp_path / name).write_text(textwrap.dedent(text))
    args = [str(tmp_path / a[2:]) if a.startswith("F:") else a for a in args]
    before = tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    res = granchain_cli(command, *args, "--out", tmp_path / "out")
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("granchain: ")
    for w in words:
        assert w in lines[0], lines[0]
    assert tree(tmp_path) == before


def test_good_physical_input_plans(tmp_path, granchain_cli):
    """A bead chain's command line, as a user types it, as a deck: it plans and writes."""
    res = granchain_cli("deck", "--material", "steel", "--diameter", "8 mm", "--v-impulse",
                        "0.5 m/s", "--gravity", "9.81 m/s^2", "--grains", "60",
                        "--out", tmp_path / "d")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "d" / "in.granchain").exists()
