//! The `hetpatrol` command. Exit codes: 0 success, 2 error (printed with its causes).
use std::process::ExitCode;

/// Every node of a launch shares this process's heap; see the dependency's note in Cargo.toml.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    match hetpatrol::cli::run(hetpatrol::cli::parse()) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("hetpatrol: error: {err:#}");
            ExitCode::from(2)
        }
    }
}
