//! One module per subcommand; each has `Args` (clap) and `run`.

pub mod check;
pub mod machine;
pub mod scene;
pub mod schema;
pub mod stones;
