//! Writers and figures.
