//! Parameter table and persistence.
