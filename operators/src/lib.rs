//! flowgrasp-operators: the algorithms, each a pure core plus its operator registration.
