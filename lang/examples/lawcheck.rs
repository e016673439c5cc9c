//! `lawcheck FILE [LIBRARY...]`: checks FILE with the given library files and prints the
//! diagnostics (a development aid; the real front end is `servolaw check`).
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut map = servolaw_lang::span::SourceMap::new();
    let mut ids = Vec::new();
    for path in &args {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        ids.push(map.add(path.as_str(), text));
    }
    let Some((&law, lib)) = ids.split_first() else {
        return;
    };
    let c = servolaw_lang::check(&map, law, lib, &servolaw_lang::Options::default());
    print!(
        "{}",
        servolaw_lang::render::human(&map, &c.diagnostics, false)
    );
    println!("law: {}", c.law.is_some());
}
