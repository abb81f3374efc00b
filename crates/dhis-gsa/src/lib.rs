//! dhis-gsa: global sensitivity analysis on the unit hypercube. Pure computation.
