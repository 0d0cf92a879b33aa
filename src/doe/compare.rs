//! Stability comparison of two sample sets.
