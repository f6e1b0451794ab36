//! The `rdv` command line (see README.md).

fn main() {
    println!("rdv {}", env!("CARGO_PKG_VERSION"));
}
