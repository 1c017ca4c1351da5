"""`suite report`: the paper's Table 1 and figures, and aggregate statistics, from the results store."""
