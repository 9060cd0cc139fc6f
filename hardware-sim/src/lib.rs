//! hardware-sim (work in progress).
