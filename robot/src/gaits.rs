//! Snake gaits (work in progress).
