"""JupyterLab saves the committed notebooks without outputs (``make lab``'s pre-save hook).

Rating in JupyterLab runs ``notebooks/rating.ipynb``, and JupyterLab saves it (autosave every two minutes):
saved outputs and widget state would make the working tree dirty, and every provenance record of the next
``make reproduce`` would say so. ``make lab`` starts JupyterLab with ``mk/lab_config.py``, which installs
:func:`strip_committed` as the contents manager's pre-save hook: a notebook saved under the repository's
``notebooks/`` folder is written with its code cells' outputs and execution counts emptied, its cells'
run-time metadata (``execution``, ``scrolled``, ``collapsed``) dropped and the notebook's own metadata
as it stands on disk, so a session rated in JupyterLab leaves the file byte-identical unless a cell's
source was edited. Nothing of a session is lost: the session log under ``ratings/`` is the record and
the window resumes from it. Notebooks elsewhere are saved as JupyterLab gives them.

Why a hook rather than a working copy: it keeps every committed notebook clean, not only the rating
notebook (a chapter notebook opened in the same JupyterLab is autosaved too), and the notebook JupyterLab
opens stays the one in the repository.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from sarl_lib import paths

#: The folder whose notebooks are saved stripped: the committed chapter and rating notebooks.
COMMITTED = paths.ROOT / "notebooks"
#: Cell metadata JupyterLab writes while running a notebook.
RUN_METADATA = ("execution", "scrolled", "collapsed")


def is_committed(file: Path) -> bool:
    """Whether ``file`` is a notebook in the repository's ``notebooks/`` folder (symbolic links resolved)."""
    file = Path(os.path.realpath(file))
    return file.suffix == ".ipynb" and file.parent == Path(os.path.realpath(COMMITTED))


def strip(content: dict[str, Any], on_disk: dict[str, Any] | None = None) -> dict[str, Any]:
    """The notebook ``content`` (nbformat 4 as a dict) without outputs, changed in place and returned.

    Code cells lose their outputs and execution count, every cell its :data:`RUN_METADATA`; the notebook's
    metadata becomes ``on_disk``'s (the file as committed) when given."""
    for cell in content.get("cells", []):
        if cell.get("cell_type") == "code":
            cell["outputs"], cell["execution_count"] = [], None
        for key in RUN_METADATA:
            cell.get("metadata", {}).pop(key, None)
    if on_disk is not None and "metadata" in on_disk:
        content["metadata"] = on_disk["metadata"]
    return content


def strip_committed(model: dict[str, Any], path: str, contents_manager: Any, **_: Any) -> None:
    """The pre-save hook (jupyter_server's ``ContentsManager.pre_save_hook``): strip a committed notebook.

    ``path`` is the API path, relative to the server's root folder; other files pass unchanged."""
    if model.get("type") != "notebook" or not isinstance(model.get("content"), dict):
        return
    file = Path(contents_manager.root_dir) / path.lstrip("/")
    if not is_committed(file):
        return
    try:
        on_disk = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        on_disk = None
    strip(model["content"], on_disk)
