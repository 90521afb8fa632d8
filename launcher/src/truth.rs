//! The plant's truth log, read with the plant's own reader (the format lives beside its writer).

pub use sitl_plant::truth_log::{parse, read, TruthError, TruthSample};
