//! objnav's integration tests: one binary over the real iTHOR data.

mod scenes;
