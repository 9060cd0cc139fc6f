//! Planar snake locomotion (work in progress).
