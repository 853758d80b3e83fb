//! The status vocabulary every solver shares: `Display` and `is_converged()` on each `Status`.

/// Implements `Display` for a status enum as the text of its derived `Debug` (`Converged`,
/// `ModelFailure("…")`): the committed reports were written with `{:?}`, so printing a status
/// with `{}` keeps them as they are.
macro_rules! debug_display {
    ($status:ty) => {
        impl std::fmt::Display for $status {
            /// The variant as its derived `Debug` prints it.
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                std::fmt::Debug::fmt(self, f)
            }
        }
    };
}

/// [`debug_display`] and `is_converged()`, true for the listed variants: those that end at a
/// solution within the solver's tolerances (the full ones, or the documented reduced ones of
/// an acceptable variant).
macro_rules! status_vocabulary {
    ($status:ty, $($converged:pat_param)|+) => {
        debug_display!($status);

        impl $status {
            /// Whether the solve ended at a solution within the solver's tolerances (the
            /// full ones, or the documented reduced ones of an acceptable variant).
            pub fn is_converged(&self) -> bool {
                matches!(self, $($converged)|+)
            }
        }
    };
}
