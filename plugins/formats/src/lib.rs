//! flowgrasp-formats: event file readers and writers.
