//! cem
