//! The `xsect` binary; everything lives in the library (`xsect::cli`).

fn main() -> std::process::ExitCode {
    xsect::cli::main()
}
