//! One module per subcommand; each has `Args` (clap) and `run`.

pub mod check;
pub mod grasp_data;
pub mod hardware;
pub mod machine;
pub mod move_joints;
pub mod plan_grasp;
pub mod plan_wall;
pub mod run;
pub mod scene;
pub mod schema;
pub mod sim;
pub mod stones;
pub mod tick;
pub mod validate;

/// The registry the command line builds trees with: the engine's built-ins, the test nodes
/// and the skills' nodes.
pub fn registry() -> cairn_bt::Registry {
    cairn_skills::wall::run::registry()
}

/// A command-line value as YAML would read a scalar: bool, integer, float, else string.
pub fn parse_scalar(s: &str) -> cairn_bt::Value {
    use cairn_bt::Value;
    match s {
        "true" => Value::Bool(true),
        "false" => Value::Bool(false),
        _ => s
            .parse::<i64>()
            .map(Value::Int)
            .or_else(|_| s.parse::<f64>().map(Value::Float))
            .unwrap_or_else(|_| Value::str(s)),
    }
}
