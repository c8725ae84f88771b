use std::process::ExitCode;

fn main() -> ExitCode {
    bumpyield::cli::main()
}
