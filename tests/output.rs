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
    // Measured 340 distinct colours.
    assert!(
        colours.len() > 100,
        "only {} colours: blank?",
        colours.len()
    );
    // Near (0, 0), p = -494 Pa (the first particle's centre): the first panel's lower-left corner
    // is within a few levels of the scale's blue end (59, 76, 192), the second panel's of its
    // red end (180, 4, 38): measured (61, 78, 192) and (181, 7, 40), at most 3 levels off;
    // bound 6.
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

/// The committed Fortran module is exactly what the generator makes from the committed header:
/// every function with the header's argument list, types and `value` attributes, every
/// constant with its value, every struct field by field.
#[test]
fn fortran_module_is_regenerated_from_the_header() {
    let root = env!("CARGO_MANIFEST_DIR");
    let fresh = std::env::temp_dir().join(format!("mrisph-fortran-{}.f90", std::process::id()));
    let status = std::process::Command::new("python3")
        .arg(format!("{root}/scripts/generate-fortran.py"))
        .arg("--output")
        .arg(&fresh)
        .status()
        .expect("python3 runs the generator");
    assert!(status.success(), "the generator failed");
    let generated = std::fs::read_to_string(&fresh).unwrap();
    std::fs::remove_file(&fresh).unwrap();
    let committed = std::fs::read_to_string(format!("{root}/include/mrisph.f90")).unwrap();
    assert!(
        generated == committed,
        "include/mrisph.f90 differs from what scripts/generate-fortran.py makes of the header: \
         run bash scripts/regenerate.sh"
    );
    // And the generator covers the header: as many interfaces as declarations.
    let header = std::fs::read_to_string(format!("{root}/include/mrisph.h")).unwrap();
    let declarations = header
        .lines()
        .filter(|l| {
            ["int mrisph_", "void mrisph_", "const char *mrisph_"]
                .iter()
                .any(|p| l.starts_with(p))
        })
        .count();
    assert_eq!(
        committed.matches("bind(c, name='mrisph_").count(),
        declarations
    );
    for name in [
        "mrisph_solver_set_int_parameter",
        "mrisph_solver_get_int_parameter",
    ] {
        assert!(committed.contains(&format!("bind(c, name='{name}')")));
    }
    assert!(committed.contains("integer(c_int), value :: parameter"));
}

/// PNG maps draw the plane: the coordinates of a 3-D set are refused as unsupported.
#[test]
fn png_maps_refuse_3d_sets() {
    use mrisph::space::{D2, D3};
    let mut set = mrisph::ParticleSet::<D3>::empty();
    set.add(&[0.5, 0.5, 0.5], &[0.1]).unwrap();
    let err = mrisph::io::png::panel_coordinates(&set).unwrap_err();
    assert!(matches!(err, mrisph::Error::Unsupported(_)), "{err}");
    assert!(err.to_string().contains("3-D"), "{err}");
    let mut plane = mrisph::ParticleSet::<D2>::empty();
    plane.add(&[0.25, 0.75], &[0.1]).unwrap();
    let (x, y) = mrisph::io::png::panel_coordinates(&plane).unwrap();
    assert_eq!((x, y), (&[0.25][..], &[0.75][..]));
}

/// The values of a named Float64 array of a `.vtp` file written with appended raw data.
fn vtp_array(file: &[u8], name: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(file);
    let at = text
        .find(&format!("Name=\"{name}\""))
        .expect("array present");
    let offset: usize = text[at..]
        .split("offset=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .and_then(|s| s.parse().ok())
        .expect("offset");
    let marker = "<AppendedData encoding=\"raw\">\n   _";
    let data = text.find(marker).expect("appended data") + marker.len();
    let start = data + offset;
    let bytes = u64::from_le_bytes(file[start..start + 8].try_into().unwrap()) as usize;
    file[start + 8..start + 8 + bytes]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// VTK files of a 3-D solver carry its z coordinates and the third velocity component.
#[test]
fn vtk_writes_3d_points() {
    use mrisph::space::D3;
    let mut set = mrisph::ParticleSet::<D3>::empty();
    let (pos, spacing) =
        mrisph::layout::block_in::<D3>([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 0.2).unwrap();
    set.add(&pos, &spacing).unwrap();
    let mut solver = mrisph::step::Solver::new(&set).unwrap();
    let w: Vec<f64> = (0..3 * spacing.len())
        .map(|k| if k % 3 == 2 { 0.5 } else { 0.0 })
        .collect();
    solver.set_velocity(&w).unwrap();
    let dir = std::env::temp_dir().join(format!("mrisph-vtk3-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("three.vtp");
    mrisph::io::vtk::write_vtp(&path, &solver).unwrap();
    let file = std::fs::read(&path).unwrap();
    assert_eq!(vtp_array(&file, "Points"), pos);
    assert_eq!(vtp_array(&file, "velocity"), w);
    let _ = std::fs::remove_dir_all(&dir);
}
