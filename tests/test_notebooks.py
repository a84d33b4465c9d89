"""The notebooks run top to bottom headless, and are committed with outputs stripped."""
from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks() -> None:
    assert {p.stem for p in NOTEBOOKS} >= {"01_trimule_validation", "02_paper_style_study", "03_swap_a_mechanism",
                                          "04_design_loads"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_outputs_are_stripped(path: Path) -> None:
    book = nbformat.read(path, as_version=4)
    for cell in book.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, f"{path.name}: strip outputs before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebooks_draw_live_and_find_descriptions_by_name(path: Path) -> None:
    code = "\n".join(cell.source for cell in nbformat.read(path, as_version=4).cells if cell.cell_type == "code")
    # figures are drawn from the result arrays, not saved PNGs shown again
    assert "display import Image" not in code and "Image(" not in code, f"{path.name} shows a saved image"
    # descriptions come from the installed catalog by name, not from a checkout's urdf/ folder
    assert '"urdf"' not in code and "urdf/" not in code and "REPO" not in code, f"{path.name} reads the checkout"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PKM_DYN_NOTEBOOK_OUT", str(tmp_path / "out"))  # the kernel inherits it: reports stay out of the tree
    kernel_tmp = tmp_path / "tmp"
    kernel_tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(kernel_tmp))  # the kernel's temporary folders go here: it must be empty after
    book = nbformat.read(path, as_version=4)
    client = NotebookClient(book, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}})
    client.execute()  # raises CellExecutionError with the failing cell's traceback
    outputs = [out for cell in book.cells if cell.cell_type == "code" for out in cell.outputs]
    images = sum(1 for out in outputs if "image/png" in out.get("data", {}))
    assert images >= 2, f"{path.name} shows fewer than two live figures"
    # no stray values: a cell's value is shown only when it is a table (a DataFrame's HTML); a
    # figure's repr or a return code is a stray line
    stray = [out["data"].get("text/plain") for out in outputs if out.get("output_type") == "execute_result"
             and "text/html" not in out["data"]]
    assert not stray, f"{path.name} prints stray values: {stray}"
    assert not any("<Figure size" in out.get("text", "") for out in outputs if out.get("output_type") == "stream")
    assert any((tmp_path / "out").rglob("*.png")), "the notebook wrote its report elsewhere"
    assert not any(kernel_tmp.iterdir()), f"{path.name} left {sorted(p.name for p in kernel_tmp.iterdir())} behind"
