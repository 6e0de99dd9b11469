"""``make lab`` saves the committed notebooks without outputs: rating in JupyterLab leaves the tree clean.

jupyter_server's own file contents manager, configured from ``mk/lab_config.py`` as ``make lab`` loads it
(``--config``), saves a run rating notebook (outputs, execution counts, widget state, run-time cell
metadata) into a folder standing for ``notebooks/``: the file stays byte-identical to the committed one. A
notebook elsewhere keeps its outputs.
"""

from __future__ import annotations

import shutil

import nbformat
import pytest
from traitlets.config import PyFileConfigLoader

from sarl_lib import paths
from sarl_lib.rating import lab_save

pytestmark = pytest.mark.filterwarnings("ignore:Overriding existing pre_save_hook")

CONFIG = paths.ROOT / "mk" / "lab_config.py"
RATING = paths.NOTEBOOKS / "rating.ipynb"


@pytest.fixture
def manager(tmp_path, monkeypatch):
    from jupyter_server.services.contents.filemanager import FileContentsManager

    committed = tmp_path / "notebooks"
    committed.mkdir()
    monkeypatch.setattr(lab_save, "COMMITTED", committed)
    config = PyFileConfigLoader(CONFIG.name, str(CONFIG.parent)).load_config()
    return FileContentsManager(root_dir=str(tmp_path), config=config)


def _as_run(nb):
    """``nb`` as JupyterLab saves it after a session: outputs, counts, widget state, cell run metadata."""
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            cell.outputs = [nbformat.v4.new_output("stream", text="protocols: ...\n")]
            cell.execution_count = i
            cell.metadata["execution"] = {"iopub.status.busy": "2026-01-01T00:00:00Z"}
            cell.metadata["scrolled"] = True
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {}}}
    nb.metadata["language_info"] = {"name": "python", "version": "3.11.99"}
    return nb


def test_a_run_rating_notebook_is_saved_as_committed(manager, tmp_path):
    target = tmp_path / "notebooks" / "rating.ipynb"
    shutil.copyfile(RATING, target)
    run = _as_run(nbformat.read(RATING, as_version=4))
    assert any(c.get("outputs") for c in run.cells)
    manager.save({"type": "notebook", "format": "json", "content": run}, "notebooks/rating.ipynb")
    assert target.read_bytes() == RATING.read_bytes()


def test_a_notebook_outside_notebooks_keeps_its_outputs(manager, tmp_path):
    run = _as_run(nbformat.read(RATING, as_version=4))
    manager.save({"type": "notebook", "format": "json", "content": run}, "elsewhere.ipynb")
    saved = nbformat.read(tmp_path / "elsewhere.ipynb", as_version=4)
    assert [c.outputs for c in saved.cells if c.cell_type == "code"][0][0]["text"] == "protocols: ...\n"


def test_make_lab_loads_the_config():
    text = (paths.ROOT / "mk" / "lab.mk").read_text()
    assert '--config="$(CURDIR)/mk/lab_config.py"' in text
