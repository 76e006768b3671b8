"""Layer 9, studies: a run, sweeps, controller comparisons, the bound, validation, the paper reproduction."""
