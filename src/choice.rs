//! Values a person picks by name (`--method pso`, `--restraint both`): each library type that a
//! command offers lists its names, each with a line of help, once, in its own module; `cli`
//! only offers that list (`cli::pick`), so no command keeps its own copy of the type.

/// A value picked by name.
pub trait Choice: Sized + Clone + Send + Sync + 'static {
    /// Every value that may be picked, with its name and a line of help (empty: none), in the
    /// order a help text lists them.
    fn choices() -> Vec<(Self, &'static str, &'static str)>;

    /// The value named `name`, if it is one of [`Choice::choices`].
    fn named(name: &str) -> Option<Self> {
        Self::choices()
            .into_iter()
            .find(|c| c.1 == name)
            .map(|c| c.0)
    }
}
