//! The `dem` program: parses the command line and runs it (see [`dem::app`]).

fn main() -> std::process::ExitCode {
    dem::app::main()
}
