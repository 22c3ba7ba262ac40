//! The committed C header must be what cbindgen generates from the current sources.

#[test]
fn committed_header_is_up_to_date() {
    let generated = include_str!(concat!(env!("OUT_DIR"), "/mrisph.h"));
    let committed =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/mrisph.h"))
            .expect("include/mrisph.h must exist");
    assert!(
        generated == committed,
        "include/mrisph.h is stale: regenerate it with `MRISPH_UPDATE_HEADER=1 cargo build` and commit it"
    );
}

#[test]
fn header_documents_every_function_and_thread_safety() {
    let header = include_str!(concat!(env!("OUT_DIR"), "/mrisph.h"));
    assert!(header.contains("Thread safety"));
    let lines: Vec<&str> = header.lines().collect();
    let mut functions = 0;
    for (k, line) in lines.iter().enumerate() {
        let is_declaration = (line.starts_with("int mrisph_")
            || line.starts_with("void mrisph_")
            || line.starts_with("const char *mrisph_"))
            && k > 0;
        if is_declaration {
            functions += 1;
            assert!(
                lines[k - 1].trim() == "*/",
                "function without a doc comment: {line}"
            );
        }
    }
    assert!(functions >= 16, "only {functions} functions found");
}
