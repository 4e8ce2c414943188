use clap::Parser;

fn main() {
    let cli = ridesweep::cli::Cli::parse();
    if let Err(e) = ridesweep::cli::main_with(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
