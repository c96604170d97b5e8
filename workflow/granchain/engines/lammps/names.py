"""The file names of a deck and of what LAMMPS writes beside it.

The run is cut into segments (``plan.schedule.segment_ends``); segment k writes
its own dump files, complete (closed by ``undump``) as soon as segment k + 1
starts; a segment is one ``run``, or several where the window grows.
"""

INPUT = "in.granchain"
DATA = "chain.data"
TABLE = "contact.table"
TABLE_KEYWORD = "CONTACT"
SCHEDULE = "snapshots.{k}.{j}.steps"    # run j of segment k
PROBE_DUMP = "probes.{k}.dump"
SNAPSHOT_DUMP = "snapshots.{k}.dump"
FRAME_DUMP = "frames.dump"              # the trajectory's frames, where the scene keeps them
FULL_DUMP = "chain.dump"
LOG = "log.lammps"
