"""SparseRows, the engine's scipy-free CSR store, and that a loaded engine does without scipy."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import sparse

from streamer.meaning.rows import SparseRows
from streamer.pipeline import Pipeline

DENSE = np.array([[0.0, 2.0, 0.0, -1.0], [0.0, 0.0, 0.0, 0.0], [3.5, 0.0, 0.25, 0.0]])


def test_rows_read_what_scipy_holds() -> None:
    rows = SparseRows.of(sparse.csr_matrix(DENSE))
    assert rows.shape == (3, 4) and rows.nnz == 4
    np.testing.assert_array_equal(rows.toarray(), DENSE)
    for i in range(3):
        np.testing.assert_array_equal(rows.dense_row(i), DENSE[i])
    assert rows.span(1) == (2, 2)
    assert rows.indices.dtype == np.int32 and rows.indptr.dtype == np.int64


def test_with_data_keeps_the_pattern() -> None:
    rows = SparseRows.of(sparse.csr_matrix(DENSE))
    halved = rows.with_data((rows.data / 2).astype(np.float32))
    assert halved.data.dtype == np.float32
    np.testing.assert_allclose(halved.toarray(), DENSE / 2)


@pytest.mark.parametrize("indptr, shape, match", [
    ([0, 1], (2, 2), "2 rows need 3"),
    ([0, 1, 3], (2, 2), "disagree"),
    ([0], (-1, 2), "negative"),
])
def test_inconsistent_rows_are_refused(indptr: list[int], shape: tuple[int, int],
                                       match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SparseRows(np.ones(2), np.zeros(2, np.int32), np.array(indptr, np.int64), shape)


def test_a_loaded_engine_imports_neither_scipy_nor_tqdm(pipeline: Pipeline) -> None:
    """scipy's sparse package alone is ~20 MB resident; building a space needs it, a loaded
    one must not (the fixture has built the cached space this child loads)."""
    code = (
        "import json, sys\n"
        "from streamer.pipeline import load_pipeline\n"
        "p = load_pipeline('default', progress=False)\n"
        "e = p.analyse('what a happy surprise')\n"
        "print(json.dumps({'top': max(e.mix, key=e.mix.get),\n"
        "    'loaded': sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'tqdm'})}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    here = pipeline.analyse("what a happy surprise").mix
    assert report["top"] == max(here, key=here.get)
    assert report["loaded"] == []
