fn main() -> std::process::ExitCode {
    gaitsweep::cli::main()
}
