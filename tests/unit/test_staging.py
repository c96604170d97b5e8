"""A live staging folder is kept and a dead one cleared."""

from granchain import store


def test_a_live_staging_folder_is_kept_and_a_dead_one_cleared(tmp_path):
    out = tmp_path / "run"
    with store.staging(out) as live:
        (live / "partial.txt").write_text("being written")
        dead = tmp_path / ".staging" / "run.partial-dead"
        dead.mkdir(parents=True)
        (dead / store.LOCK).write_text("")        # its process is gone: nobody holds the lock
        with store.staging(out) as other:         # a second run of the same folder
            assert live.exists() and not dead.exists()
            (other / "x").write_text("y")
            store.publish(other, out)
        assert (out / "x").read_text() == "y" and not (out / store.LOCK).exists()
        assert live.exists()



def test_a_working_folder_removed_while_it_is_listed_holds_nothing(tmp_path, monkeypatch):
    """Another process removes .staging once empty (``publish._tidy``): a
    staging that lists it just then, after seeing it, finds nothing to recover
    and makes it again, rather than failing (4 scenes of 10,000 did)."""
    import importlib
    import pathlib
    publish = importlib.import_module("granchain.store.publish")   # the module, not the function
    (tmp_path / ".staging").mkdir()
    real = pathlib.Path._scandir

    def vanished(self):
        if self.name == ".staging":
            self.rmdir()
            raise FileNotFoundError(2, "No such file or directory", str(self))
        return real(self)
    monkeypatch.setattr(pathlib.Path, "_scandir", vanished)
    assert publish._hidden(tmp_path / "run", "partial") == []
    monkeypatch.setattr(pathlib.Path, "_scandir", real)
    with store.staging(tmp_path / "run") as tmp:
        store.publish(tmp, tmp_path / "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
