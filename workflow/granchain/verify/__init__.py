"""``granchain verify DIR``: is a stored run, a whole sweep folder, a shared
results folder, or every results folder under DIR, intact?

By role: ``runs`` (a run folder against its manifest and its files against
each other; a sweep folder's index against its scenes) and ``folders``
(shared folders against their ``shared.json``, study folders, folders of
result folders; ``check``, the entry point, and ``share``).
"""

from .folders import Report, check, check_all, check_study, kind, result_folders, share, verify
from .runs import check_run, check_sweep

__all__ = ["Report", "check", "check_all", "check_run", "check_study", "check_sweep", "kind",
           "result_folders", "share", "verify"]
