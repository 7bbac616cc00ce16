//! trainer (work in progress; nothing is exported yet).
