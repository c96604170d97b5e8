"""The Python API as a notebook uses it: ``granchain.run`` in a process that has
its own matplotlib backend and figures, and that must not be forked."""

import json
import subprocess
import sys
import textwrap


from granchain import RunRecord, Scene, run


PROGRAM = textwrap.dedent("""
    import json, os, sys
    import matplotlib
    matplotlib.use("pdf")                      # the user's choice, not granchain's
    import matplotlib.pyplot as plt
    mine = plt.figure()                        # a figure of the user's, open in pyplot

    def no_fork(*args, **kwargs):
        raise RuntimeError("granchain forked the process")
    os.fork = no_fork                          # what multiprocessing's fork context calls

    import granchain
    record = granchain.run(granchain.Scene(grains=300, v_impulse=0.01), out=sys.argv[1])
    print(json.dumps({
        "backend": matplotlib.get_backend(), "figures": plt.get_fignums(),
        "mine_alive": plt.fignum_exists(mine.number),
        "status": record.status, "velocity": record.exponents["velocity"]["exponent"],
        "exponents": sorted(record.exponents), "probe_shape": list(record.probes["velocity"].shape),
        "grains": record.probes["grain"].tolist(), "out": str(record.out)}))
""")


def test_run_from_a_process_with_its_own_backend(tmp_path):
    res = subprocess.run([sys.executable, "-c", PROGRAM, str(tmp_path / "demo")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["backend"] == "pdf"                         # unchanged
    assert out["figures"] == [1] and out["mine_alive"]     # granchain opened none in pyplot
    assert out["status"] == "ok"
    assert out["exponents"] == ["displacement", "rise_time", "speed", "velocity", "width"]
    assert -0.3 < out["velocity"] < -0.2                   # a weak-impulse exponent
    t, p = out["probe_shape"]
    assert p == len(out["grains"]) and t > 100
    assert out["out"] == str(tmp_path / "demo")
    assert (tmp_path / "demo" / "peaks.png").stat().st_size > 0


def test_a_record_loads_back_equal(tmp_path):
    rec = run(Scene(grains=200, v_impulse=0.01, engine="reference"), out=tmp_path / "r")
    assert rec.ok and rec.status == "ok" and rec.failure is None and rec.message is None
    again = RunRecord.load(tmp_path / "r")
    assert again == rec                                    # every field but the arrays
    assert (again.probes["velocity"] == rec.probes["velocity"]).all()
    assert json.loads((tmp_path / "r" / "record.json").read_text())["status"] == "ok"
    assert rec.summary()["scene"]["grains"] == 200
