"""Sphinx's configuration: the pages of docs/ (Markdown, through MyST) around an
API reference built from the package's docstrings (``api.md``).

Build with ``pip install -e '.[docs]' && sphinx-build -W -b html docs build/docs``;
``tests/docs`` builds it the same way and fails on any warning.

The pages were written to be read on the repository's host as well, so they
link to files outside docs/ (``../README.md``, ``../results/...``) and to data
files beside them (``scenes/*.toml``, ``calibration/``) that are no pages of
this site. ``repository_links`` points each such link at the file in the
repository (``REPOSITORY`` below, the ``Source`` URL of pyproject.toml), so
every link of the built site resolves, and a link to a page that does not
exist is still a warning.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "workflow"))     # the source tree's package, installed or not

_project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
REPOSITORY = _project["urls"]["Source"].rstrip("/")
BRANCH = "main"

project = "granchain"
author = "The granchain developers"
copyright = "2026, The granchain developers"
release = version = _project["version"]

extensions = ["myst_parser", "sphinx.ext.autodoc"]
source_suffix = {".md": "markdown"}
root_doc = "index"
# not pages: the scene and calibration files the pages show, and notebooks (the
# test suite executes docs/*.ipynb; they are not part of this site)
exclude_patterns = ["calibration", "scenes", "*.ipynb", "**/*.ipynb", "**/.ipynb_checkpoints",
                    "_build"]

myst_heading_anchors = 3          # the pages link to sections by their GitHub-style anchors

autodoc_member_order = "bysource"
autodoc_typehints = "signature"

html_theme = "alabaster"
html_title = f"granchain {release}"
html_theme_options = {"description": "waves in a vertical granular chain under gravity",
                      "github_banner": False}

# -- links that leave the site --------------------------------------------------

_LINK = re.compile(r"\]\((?P<target>[^)\s]+)\)")
_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def repository_link(target: str, docname: str, documents) -> str | None:
    """The repository's URL for a relative link ``target`` of the page ``docname``
    that names an existing file or folder of the repository but no page of this
    site (outside docs/, or a data file), or None for a link to a page, a
    section, an absolute URL or something that does not exist."""
    if _SCHEME.match(target) or target.startswith(("#", "/")):
        return None
    path, _, anchor = target.partition("#")
    resolved = (DOCS / docname).parent.joinpath(path).resolve()
    try:
        inside = resolved.relative_to(DOCS)
    except ValueError:
        inside = None
    if inside is not None and inside.suffix == ".md" and inside.with_suffix("").as_posix() in documents:
        return None
    if not resolved.exists():
        return None       # a page or file that does not exist: left to MyST, which warns
    try:
        in_repository = resolved.relative_to(ROOT).as_posix()
    except ValueError:
        return None       # outside the repository: likewise
    kind = "tree" if resolved.is_dir() or path.endswith("/") else "blob"
    return f"{REPOSITORY}/{kind}/{BRANCH}/{in_repository}" + (f"#{anchor}" if anchor else "")


def repository_links(app, docname: str, source: list) -> None:
    """``source-read``: rewrite the page's links that name no page (``repository_link``),
    outside fenced code blocks."""
    documents = app.env.found_docs
    lines, fence = [], None
    for line in source[0].splitlines(keepends=True):
        stripped = line.lstrip()
        if fence is None and stripped.startswith(("```", "~~~")):
            fence = stripped[:3]
        elif fence is not None and stripped.startswith(fence):
            fence = None
        elif fence is None:
            line = _LINK.sub(lambda m: "](" + (repository_link(m["target"], docname, documents)
                                               or m["target"]) + ")", line)
        lines.append(line)
    source[0] = "".join(lines)


def setup(app):
    app.connect("source-read", repository_links)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
