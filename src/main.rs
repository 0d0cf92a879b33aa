//! `remora` command-line entry point. All logic lives in the library (`remora::cli`).

fn main() {
    std::process::exit(remora::cli::main_entry());
}
