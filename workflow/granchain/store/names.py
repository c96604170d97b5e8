"""The hidden names the store keeps in and beside the folders it publishes."""

MARKER = ".granchain"       # in every folder that publish() writes
MANIFEST = "manifest.json"  # in every folder that publish() writes: its files, sizes, hashes
LOCK = ".staging.lock"      # in a staging folder, locked while its process builds it
BASE = ".staging.base"      # in a staging folder: the publication of its target it started from
WORK = ".staging"           # beside the folders publish() writes: its hidden working folders
CLAIMS = ".claims"          # beside the run folders of a sweep: one lock file per key
CREDENTIALS = ".granchain-tls-"   # in a sweep's OUT while its batch jobs run: their TLS files
