//! Output files: PNG maps decoded and checked; the Fortran module in step with the C header.

use mrisph::io::png::{write_panels, ColourMap, ColourScale, Panel};

fn decode(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Two panels of the Taylor-Green pressure on the band layout: the file has the size the writer
/// reports, is not blank, shows the extreme colours of the scale where the field takes them, and
/// the white margins stay white.
#[test]
fn pressure_map_png() {
    let (pos, spacing) = mrisph::layout::band_layout(0.025, 0.0125, 0.0);
    let x: Vec<f64> = pos.chunks(2).map(|p| p[0]).collect();
    let y: Vec<f64> = pos.chunks(2).map(|p| p[1]).collect();
    let tg = mrisph::taylor_green::TaylorGreen::RE_1E6;
    let p: Vec<f64> = x
        .iter()
        .zip(&y)
        .map(|(&x, &y)| tg.pressure(x, y, 0.0))
        .collect();
    let minus: Vec<f64> = p.iter().map(|v| -v).collect();
    let dir = std::env::temp_dir().join(format!("mrisph-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("pressure.png");
    let panels = [
        Panel {
            title: "p",
            x: &x,
            y: &y,
            spacing: &spacing,
            values: &p,
        },
        Panel {
            title: "-p",
            x: &x,
            y: &y,
            spacing: &spacing,
            values: &minus,
        },
    ];
    let scale = ColourScale {
        map: ColourMap::Diverging,
        min: -500.0,
        max: 500.0,
        label: "p [Pa]".into(),
    };
    let (w, h) = write_panels(&path, &panels, &scale, 200).unwrap();
    let (dw, dh, rgb) = decode(&path);
    assert_eq!((dw, dh), (w, h));
    assert_eq!(h, 200 + 16 + 28 + 16);
    let pixel = |px: u32, py: u32| {
        let k = 3 * (py * w + px) as usize;
        [rgb[k], rgb[k + 1], rgb[k + 2]]
    };
    let mut colours: Vec<[u8; 3]> = (0..w * h).map(|k| pixel(k % w, k / w)).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 100,
        "only {} colours: blank?",
        colours.len()
    );
    // Near (0, 0), p = -494 Pa (the first particle's centre): the first panel's lower-left corner
    // is within a few levels of the scale's blue end (59, 76, 192), the second panel's of its
    // red end (180, 4, 38).
    let (x0, y0, side) = (16, 16 + 28, 200);
    let near = |a: [u8; 3], b: [u8; 3]| a.iter().zip(&b).all(|(x, y)| x.abs_diff(*y) <= 6);
    let blue = pixel(x0 + 3, y0 + side - 4);
    let red = pixel(x0 + side + 16 + 3, y0 + side - 4);
    assert!(near(blue, [59, 76, 192]), "{blue:?}");
    assert!(near(red, [180, 4, 38]), "{red:?}");
    assert_eq!(pixel(1, 1), [255, 255, 255]);
    // Bad input is an error, not a file.
    let bad = ColourScale {
        min: 1.0,
        max: 1.0,
        ..scale.clone()
    };
    assert!(write_panels(&dir.join("bad.png"), &panels, &bad, 200).is_err());
    assert!(!dir.join("bad.png").exists());
    assert!(write_panels(&dir.join("no/such/dir.png"), &panels, &scale, 200).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every function and constant of the C header has its Fortran counterpart with the same value.
#[test]
fn fortran_module_matches_the_header() {
    let root = env!("CARGO_MANIFEST_DIR");
    let header = std::fs::read_to_string(format!("{root}/include/mrisph.h")).unwrap();
    let module = std::fs::read_to_string(format!("{root}/include/mrisph.f90")).unwrap();
    let mut functions = 0;
    for line in header.lines() {
        let decl = line
            .strip_prefix("int ")
            .or_else(|| line.strip_prefix("void "))
            .or_else(|| line.strip_prefix("const char *"));
        if let Some(rest) = decl {
            if let Some(name) = rest.split('(').next().filter(|n| n.starts_with("mrisph_")) {
                functions += 1;
                assert!(
                    module.contains(&format!("bind(c, name='{name}')")),
                    "{name} has no Fortran interface: run python3 scripts/generate-fortran.py"
                );
            }
        }
        if let Some(rest) = line.strip_prefix("#define MRISPH_") {
            let mut parts = rest.split_whitespace();
            let (name, value) = (parts.next().unwrap(), parts.next());
            if let Some(value) = value {
                let want = format!("MRISPH_{name} = {value}\n");
                assert!(module.contains(&want), "Fortran module lacks {want:?}");
            }
        }
    }
    assert!(functions >= 37);
    assert_eq!(
        module.matches("bind(c, name='mrisph_").count(),
        functions,
        "extra Fortran interfaces"
    );
}
