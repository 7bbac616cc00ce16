//! reward-shaping (work in progress; nothing is exported yet).
