"""Study tools on the model: the offline loop and what is computed from its runs.

- scenarios:           the paper's scenarios (Fig. 3, 4, 8, Table 2)
- simulate:            the offline sampled-data loop (sensor -> controller -> converter
                       -> plant), the node graph's reference
- metrics:             amplitude, stuck time, VRF, ... of a run
- reproduce:           the paper's figures and tables (rigctl reproduce)
- controller_variants: the paper's SMC against its predictive and observer-fed
                       variants, and their robustness to model error
- sweep:               parameter grids (rigctl sweep)
- plots:               the paper's figures with matplotlib
"""
