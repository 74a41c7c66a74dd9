//! Prints the files generated from the variable tables:
//! `uamkit-fmu-describe xml 2|3 plant|controller|trivial`, `html 2|3 MODEL`, `markdown MODEL`,
//! `token MODEL`.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage =
        "usage: uamkit-fmu-describe xml|html 2|3 plant|controller|trivial | markdown MODEL | token MODEL";
    let text = match args
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        ["xml", v, m] | ["html", v, m] => {
            let what = if args[0] == "xml" { 0 } else { 1 };
            v.parse::<u32>()
                .ok()
                .and_then(|v| uamkit_fmu::describe_text(what, v, m))
        }
        ["markdown", m] => uamkit_fmu::describe_text(2, 2, m),
        ["token", m] => uamkit_fmu::model_by_name(m).map(|k| k.table().token.clone() + "\n"),
        _ => None,
    };
    match text {
        Some(t) => print!("{t}"),
        None => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}
