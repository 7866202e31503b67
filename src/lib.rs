//! flowgrasp facade.
