//! The `dem` program: parses the command line and runs it (see [`dem::cli`]).

fn main() -> std::process::ExitCode {
    dem::cli::main()
}
