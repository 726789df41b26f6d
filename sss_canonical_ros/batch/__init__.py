"""Batch: a survey archive (many bags, ``.mcap`` and ``.xtf`` files) replayed on Dask
distributed, an embedded LocalCluster by default or a running cluster by address.

Each input becomes ``OUTDIR/<name>/`` holding ``canonical/`` (the canonical bag) and
``canonical.npz``, exactly as ``replay INPUT -o ... --npz`` writes them; ``OUTDIR/manifest.json``
says what became of every input (docs/spec.md section 6, docs/batch.md). One bad input fails
alone; a rerun skips the inputs whose outputs are complete for the same input and parameters.
``--mosaic`` builds the GeoTIFF mosaic of them all on the cluster (:mod:`.mosaic`).

>>> from sss_canonical_ros.batch import Status
>>> [s.value for s in Status]
['ok', 'failed', 'skipped', 'pending']
"""

from sss_canonical_ros.batch.inputs import BAG, NPZ, BatchInput, InputTask, find_inputs, input_hash
from sss_canonical_ros.batch.manifest import MANIFEST, Entry, Manifest, Status
from sss_canonical_ros.batch.mosaic import BatchMosaic
from sss_canonical_ros.batch.run import BatchInterrupted, BatchSummary, batch
from sss_canonical_ros.batch.tasks import DONE, run_input

__all__ = [
    "BAG",
    "DONE",
    "MANIFEST",
    "NPZ",
    "BatchInput",
    "BatchInterrupted",
    "BatchMosaic",
    "BatchSummary",
    "Entry",
    "InputTask",
    "Manifest",
    "Status",
    "batch",
    "find_inputs",
    "input_hash",
    "run_input",
]
