//! The `flowgrasp` command line: the library's entry point with no operator added.

fn main() -> std::process::ExitCode {
    flowgrasp::cli::main_with(|_| {})
}
