//! Design and analysis of experiments: designs, model matrices, least squares,
//! ANOVA, response-surface analysis and optimisation. A pure library: no I/O.
