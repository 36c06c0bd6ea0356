//! Expansion to second order about a point (in progress).
