"""Study tools on the model: the offline loop and what is computed from its runs.

- scenarios:           the paper's scenarios (Fig. 3, 4, 8, Table 2)
- simulate:            the offline sampled-data loop (sensor -> controller -> converter
                       -> plant), the node graph's reference
- metrics:             amplitude, stuck time, VRF, ... of a run
- reproduce:           the paper's figures and tables (rigctl reproduce)
- controller_variants: the paper's SMC against its predictive and observer-fed
                       variants, and their robustness to model error
- engine:              the studies' runs as chunks of Dask tasks (embedded or running
                       cluster), kernels loaded once per worker
- store:               a study's folder: chunk files as they come (resumable), its table
- sweep:               parameter grids (rigctl sweep)
- montecarlo:          rigs drawn from parameter distributions (rigctl montecarlo)
- stability_map:       a metric over two parameters, stick-slip outlined (rigctl map)
- plots:               the paper's figures with matplotlib
"""
