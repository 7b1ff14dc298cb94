//! The `tecpiv` command: parse arguments, run, map errors to exit codes
//! (0 success, 1 some of the work failed, 2 usage or fatal error).

fn main() {
    std::process::exit(tecpiv::cli::main_with_args(std::env::args_os()));
}
