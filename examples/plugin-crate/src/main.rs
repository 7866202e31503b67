//! `my-flowgrasp`: the whole `flowgrasp` command line (run, check, describe, operators,
//! experiments, ...) with this crate's operator registered beside the built-in ones.

mod rotate180;

fn main() -> std::process::ExitCode {
    flowgrasp::cli::main_with(|registry| {
        registry.register(rotate180::spec());
    })
}
