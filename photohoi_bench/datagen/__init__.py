"""datagen stage: the grasp data engine that trains the priors (issue 5).

- :mod:`~photohoi_bench.datagen.corpus`: >= 1,000 training shapes (library variants + primitives),
  the protocol instances held out;
- :mod:`~photohoi_bench.datagen.energy`: the grasp energies and their weights;
- :mod:`~photohoi_bench.datagen.synthesis`: batched torch grasp optimisation and the pre-filter;
- task conditioning by parts (coarse affordance labels) comes from :mod:`~photohoi_bench.objects.affordance`;
- :mod:`~photohoi_bench.datagen.labels`: surface samples and per-point contact maps;
- :mod:`~photohoi_bench.datagen.dataset`: physics validation, NPZ shards, manifest, stats.

This stage may use ``sim/`` (training-time physics); ``methods/`` only sees the trained weights.
"""

from photohoi_bench.datagen.dataset import (
    DATASET_FORMAT, DATASET_VERSION, DatasetError, GeneratorConfig, Manifest, dataset_stats, generate_dataset,
    load_shard,
)

__all__ = ["DATASET_FORMAT", "DATASET_VERSION", "DatasetError", "GeneratorConfig", "Manifest", "dataset_stats",
           "generate_dataset", "load_shard"]
