//! The `dem` program: parses the command line and runs it (see [`dem::cli`]).

/// Large arrays on staggered page offsets (no 4K aliasing between the particle arrays).
#[global_allocator]
static ALLOC: dem::alloc::Staggered = dem::alloc::Staggered;

fn main() -> std::process::ExitCode {
    dem::cli::main()
}
