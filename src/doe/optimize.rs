//! Numerical optimisation (Derringer–Suich desirability).
