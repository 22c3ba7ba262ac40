//! The committed C header: what cbindgen generates from the current sources, every name
//! prefixed, every function present and documented as C (no Markdown headings), with its list
//! of errors.

mod common;

#[test]
fn committed_header_is_up_to_date() {
    let generated = include_str!(concat!(env!("OUT_DIR"), "/mrisph.h"));
    assert!(
        generated == common::header(),
        "include/mrisph.h is stale: regenerate it with `bash scripts/regenerate.sh` and commit it"
    );
}

/// Nothing un-prefixed reaches the header: every macro starts with MRISPH_ (the include guard
/// is MRISPH_H), every type with Mrisph, every function with mrisph_.
#[test]
fn every_name_in_the_header_is_prefixed() {
    let header = common::header();
    let mut checked = 0;
    for line in header.lines() {
        if let Some(rest) = line.strip_prefix("#define ") {
            let name = rest.split_whitespace().next().unwrap_or("");
            assert!(name.starts_with("MRISPH_"), "un-prefixed macro {name}");
            checked += 1;
        }
        if let Some(rest) = line.strip_prefix("typedef ") {
            // `typedef struct Name Name;`, `typedef struct Name {` or a function pointer
            // `typedef void (*Name)(...);`.
            let name = match rest.split_once("(*") {
                Some((_, tail)) => tail.split(')').next().unwrap_or(""),
                None => rest
                    .trim_end_matches([';', '{', ' '])
                    .rsplit(' ')
                    .next()
                    .unwrap_or(""),
            };
            assert!(
                name.starts_with("Mrisph"),
                "un-prefixed type {name} in {line}"
            );
            checked += 1;
        }
        if line.starts_with("} ") && line.ends_with(';') {
            let name = line.trim_start_matches("} ").trim_end_matches(';');
            assert!(name.starts_with("Mrisph"), "un-prefixed type {name}");
        }
        let is_declaration = ["int ", "void ", "const char *"]
            .iter()
            .any(|p| line.starts_with(p))
            && line.contains('(');
        if is_declaration {
            let name = line
                .split('(')
                .next()
                .unwrap()
                .rsplit([' ', '*'])
                .next()
                .unwrap();
            assert!(name.starts_with("mrisph_"), "un-prefixed function {name}");
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} names checked");
}

/// The exported functions of the sources (`#[no_mangle] pub unsafe extern "C" fn` or
/// `pub extern "C" fn` in src/ffi).
fn exported_functions() -> Vec<String> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/src/ffi");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (k, l) in lines.iter().enumerate() {
            if l.trim() == "#[no_mangle]" {
                let decl = lines[k + 1];
                let name = decl.split("fn ").nth(1).unwrap().split('(').next().unwrap();
                names.push(name.to_string());
            }
        }
    }
    names.sort();
    names
}

/// Every exported function is declared in the header, and nothing else is; each has a doc
/// comment written as C documentation (no Markdown headings such as "# Safety").
#[test]
fn header_declares_and_documents_every_exported_function() {
    let documented = common::documented_errors();
    let mut declared: Vec<String> = documented.keys().cloned().collect();
    declared.sort();
    let exported = exported_functions();
    assert_eq!(declared, exported, "header and sources disagree");
    let header = common::header();
    assert!(header.contains("Thread safety"));
    assert!(
        !header
            .lines()
            .any(|l| l.trim_start_matches([' ', '*']).starts_with("# ")),
        "a Markdown heading in the header's comments"
    );
    let lines: Vec<&str> = header.lines().collect();
    for (k, line) in lines.iter().enumerate() {
        if line.starts_with("int mrisph_")
            || line.starts_with("void mrisph_")
            || line.starts_with("const char *mrisph_")
        {
            assert!(
                lines[k - 1].trim() == "*/",
                "function without a doc comment: {line}"
            );
        }
    }
    // Every function that returns a status lists its errors (the void destroy and version
    // functions and the two string getters return none).
    let statusless = [
        "mrisph_version",
        "mrisph_library_abi_version",
        "mrisph_last_error_message",
        "mrisph_status_name",
        "mrisph_particles_destroy",
        "mrisph_solver_destroy",
        "mrisph_vtk_series_destroy",
    ];
    for (name, errors) in &documented {
        if statusless.contains(&name.as_str()) {
            assert!(errors.is_none(), "{name} documents errors it cannot return");
        } else {
            let errors = errors
                .as_ref()
                .unwrap_or_else(|| panic!("{name} has no Errors: paragraph"));
            assert!(!errors.is_empty(), "{name} lists no error");
            for e in errors {
                common::status_value(e);
            }
        }
    }
}

/// The declarations come in the order a user meets them.
#[test]
fn header_groups_declarations_in_the_order_of_use() {
    let header = common::header();
    let position = |name: &str| {
        header
            .find(&format!("{name}("))
            .unwrap_or_else(|| panic!("{name} missing"))
    };
    let order = [
        "mrisph_version",
        "mrisph_status_name",
        "mrisph_particles_create",
        "mrisph_particles_set_threads",
        "mrisph_gradient",
        "mrisph_stencil_fallbacks",
        "mrisph_solver_create",
        "mrisph_solver_step",
        "mrisph_solver_get_stats",
        "mrisph_solver_write_vtk",
        "mrisph_write_png",
        "mrisph_solver_save",
        "mrisph_solver_load",
    ];
    for pair in order.windows(2) {
        assert!(
            position(pair[0]) < position(pair[1]),
            "{} should come before {}",
            pair[0],
            pair[1]
        );
    }
    let macro_position = |name: &str| header.find(&format!("#define {name} ")).unwrap();
    assert!(macro_position("MRISPH_ERROR_UNSUPPORTED") < macro_position("MRISPH_MR_FIXED"));
    assert!(macro_position("MRISPH_OPERATOR_HIGH_ORDER") < macro_position("MRISPH_PARAM_DENSITY"));
    assert!(macro_position("MRISPH_PARAM_DENSITY") < macro_position("MRISPH_FIELD_POSITION"));
}

/// Structs that may grow carry their size: every struct of the header has `size_t size` as its
/// first member (the caller sets it to sizeof the struct; the library refuses layouts it does
/// not know), except MrisphPanel, an array element whose layout is fixed within an ABI version.
#[test]
fn growable_structs_carry_their_size_first() {
    let header = common::header();
    let mut sized = Vec::new();
    let mut rest = header.as_str();
    while let Some(start) = rest.find("typedef struct Mrisph") {
        let after = &rest[start + "typedef struct ".len()..];
        let name: String = after.chars().take_while(|c| c.is_alphanumeric()).collect();
        if !after[name.len()..].starts_with(" {") {
            // An opaque handle type: no members.
            rest = after;
            continue;
        }
        let body = &after[after.find('{').unwrap() + 1..after.find('}').unwrap()];
        let first_member = body
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty() && !l.starts_with("/**") && !l.starts_with('*'))
            .unwrap_or_else(|| panic!("{name} has no member"));
        if name != "MrisphPanel" {
            assert_eq!(
                first_member, "size_t size;",
                "{name} does not carry its size first"
            );
            sized.push(name);
        }
        rest = &after[after.find('}').unwrap()..];
    }
    assert!(sized.contains(&"MrisphStats".to_string()), "{sized:?}");
}
