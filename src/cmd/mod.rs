//! One module per subcommand; each has an `Args` (clap) and a `run` returning the exit
//! code: 0 success, 1 the input has errors, 2 usage or I/O error.

pub mod check;
pub mod model;
