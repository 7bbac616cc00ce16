//! agents (work in progress; nothing is exported yet).
