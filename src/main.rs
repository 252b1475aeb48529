//! The `calib` binary: a thin shell around [`calib::cli::run`].
fn main() -> std::process::ExitCode {
    match calib::cli::run(std::env::args_os()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            calib::cli::exit_code(&e)
        }
    }
}
