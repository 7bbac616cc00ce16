//! Integration tests over the real iTHOR data.
