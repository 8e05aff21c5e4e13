//! Fuzz target: the corrections file (`frame,u,v` or `frame,absent`) on
//! arbitrary text. Whatever the text: an error naming the file and line, or
//! corrections whose pixels are finite.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match reconstruct::Corrections::parse(&text, Path::new("corrections.csv")) {
        Ok(c) => {
            for correction in c.by_frame.values() {
                if let reconstruct::Correction::At(p) = correction {
                    assert!(p.x.is_finite() && p.y.is_finite());
                }
            }
        }
        Err(e) => assert!(e.to_string().contains("corrections.csv"), "{e}"),
    }
});
