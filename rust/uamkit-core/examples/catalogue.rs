//! Prints the controller catalogue table of `docs/controllers.md` (between its
//! `<!-- catalogue: begin -->` and `<!-- catalogue: end -->` markers).

fn main() {
    print!("{}", uamkit_core::control::catalogue_markdown());
}
