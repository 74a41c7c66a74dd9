//! Prints the controller catalogue tables of `docs/controllers.md`: the flight
//! controllers' (between its `<!-- catalogue: begin -->` and `<!-- catalogue: end -->`
//! markers), then the arm controllers' (between `<!-- arm catalogue: begin -->` and
//! `<!-- arm catalogue: end -->`), each after a line naming its markers.
//!
//! ```text
//! cargo run -p uamkit-control --example catalogue
//! ```

use uamkit_control::markdown::write_catalogue;

fn main() {
    for (markers, kinds) in [
        ("catalogue", uamkit_control::registry::KINDS),
        ("arm catalogue", uamkit_control::arm::KINDS),
    ] {
        let mut s = String::new();
        write_catalogue(&mut s, kinds).expect("writing to a String");
        println!("<!-- {markers}: begin -->");
        print!("{s}");
        println!("<!-- {markers}: end -->");
    }
}
