//! Fuzz target: any UTF-8 text through parse + check + both renderers must not panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use servolaw_lang::span::SourceMap;
use servolaw_lang::{check, render, Options};

fuzz_target!(|data: &[u8]| {
    // The CLI rejects non-UTF-8 input before parsing; the parser takes &str.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut map = SourceMap::new();
    let law = map.add("fuzz.law", text);
    let lib = map.add(
        "lib.law",
        "fn twice(x: vec[k]) -> vec[k] {\n    return 2 * x;\n}\n",
    );
    let checked = check(&map, law, &[lib], &Options::default());
    let _ = render::human(&map, &checked.diagnostics, false);
    let _ = render::json(&map, &checked.diagnostics);
});
