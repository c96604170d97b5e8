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
