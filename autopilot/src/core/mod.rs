//! Commander, mission and reference path: pure, time passed in.
