//! Hostile pickles (issue 52): inputs that made the reader panic get an error instead. Each input
//! is a few dozen bytes built here opcode by opcode; the shapes are the fuzzer's.

use vms_motion::readers::pickle::parse;

/// SHORT_BINUNICODE of `s`.
fn text(s: &str) -> Vec<u8> {
    let mut v = vec![0x8c, s.len() as u8];
    v.extend_from_slice(s.as_bytes());
    v
}

/// LONG1 of a non-negative `x` (8 bytes, little-endian).
fn long(x: u64) -> Vec<u8> {
    let mut v = vec![0x8a, 8];
    v.extend_from_slice(&x.to_le_bytes());
    v
}

/// A tuple of `items` (MARK … TUPLE).
fn tuple(items: &[Vec<u8>]) -> Vec<u8> {
    let mut v = vec![b'('];
    items.iter().for_each(|i| v.extend_from_slice(i));
    v.push(b't');
    v
}

/// GLOBAL module.name.
fn global(module: &str, name: &str) -> Vec<u8> {
    format!("c{module}\n{name}\n").into_bytes()
}

/// numpy.dtype(code, False, True).
fn dtype(code: &str) -> Vec<u8> {
    let mut v = global("numpy", "dtype");
    v.extend(tuple(&[text(code), vec![0x89], vec![0x88]]));
    v.push(b'R');
    v
}

/// An ndarray by `_reconstruct` + BUILD with state (1, shape, dtype, fortran, raw).
fn ndarray(shape: &[u64], code: &str, fortran: bool, raw: &[u8]) -> Vec<u8> {
    let mut v = vec![0x80, 2];
    v.extend(global("numpy.core.multiarray", "_reconstruct"));
    v.extend([b')', b'R']);
    let mut bytes = vec![b'C', raw.len() as u8];
    bytes.extend_from_slice(raw);
    v.extend(tuple(&[
        vec![b'K', 1],
        tuple(&shape.iter().map(|&d| long(d)).collect::<Vec<_>>()),
        dtype(code),
        vec![if fortran { 0x88 } else { 0x89 }],
        bytes,
    ]));
    v.extend([b'b', b'.']);
    v
}

fn refused(bytes: &[u8], what: &str) {
    let e = parse(bytes).expect_err(what).to_string();
    eprintln!("{what}: {e}");
}

/// Cause 1: a dtype name whose first character is not ASCII (19 bytes) panicked on a char
/// boundary; it is read as the unknown dtype it is.
#[test]
fn a_non_ascii_dtype_name_is_no_panic() {
    let b = [
        0x80, 0x04, 0x8c, 0x05, b'n', b'u', b'm', b'p', b'y', 0x8c, 0x05, b'd', b't', b'y', b'p',
        b'e', 0x93, 0x28, 0x8c, 0x02, 0xc3, 0xa9, 0x89, 0x88, 0x74, 0x52, 0x2e,
    ];
    // A dtype value comes back (nothing panics); using it as an array's dtype is refused.
    assert!(parse(&b).is_ok());
    let e = parse(&ndarray(&[1], "é", false, &[0; 8]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("unsupported dtype"), "{e}");
}

/// Cause 2: shapes whose element count overflows wrapped to a small count that passed the size
/// check, then asked for an impossible allocation; now the shape itself is refused.
#[test]
fn shapes_whose_element_count_overflows_are_refused() {
    let e = parse(&ndarray(&[1 << 62], "<f8", false, &[0; 8]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cannot be addressed") || e.contains("does not match"),
        "{e}"
    );
    // (2^62 + 1) × 4 wraps to 4: the 32 bytes of 4 values matched it.
    let e = parse(&ndarray(&[(1 << 62) + 1, 4], "<f8", false, &[0; 32]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("more elements than can be addressed"), "{e}");
    // joblib's wrapper: (2^61, 23) with no bytes after it.
    let mut v = vec![0x80, 2];
    v.extend(global("joblib.numpy_pickle", "NumpyArrayWrapper"));
    v.extend([b')', 0x81, b'}', b'(']);
    v.extend(text("shape"));
    v.extend(tuple(&[long(1 << 61), vec![b'K', 23]]));
    v.extend(text("dtype"));
    v.extend(dtype("<f8"));
    v.extend(text("order"));
    v.extend(text("C"));
    v.extend([b'u', b'b', b'.']);
    refused(&v, "joblib (2^61, 23)");
}

/// Cause 3: a Fortran-order array of a wrapping shape indexed past its output; refused before.
#[test]
fn a_fortran_array_of_a_wrapping_shape_is_refused() {
    let e = parse(&ndarray(&[(1 << 62) + 1, 4], "<f8", true, &[0; 32]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("more elements than can be addressed"), "{e}");
    // A legitimate Fortran array still reads, in C order.
    let raw: Vec<u8> = [1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let v = parse(&ndarray(&[2, 3], "<f8", true, &raw)).unwrap();
    let vms_motion::readers::pickle::Value::Array(a) = v else {
        panic!("{v:?}")
    };
    assert_eq!(a.shape, vec![2, 3]);
    assert_eq!(a.data, vec![1.0, 3.0, 5.0, 2.0, 4.0, 6.0]);
}

/// Cause 6: a valid 2-frame clip with a frame rate of 1e-6 Hz asked for 9.2 GB when resampled,
/// 1e-300 Hz wrapped to a 0-frame clip and 1e9 Hz became one frame; the source rate must lie in
/// 1–1,000 Hz, and the error names the file and the field.
#[test]
fn frame_rates_outside_the_capture_range_are_refused() {
    use vms_motion::clip::Locator;
    use vms_motion::validate::{check_source, SOURCE_FPS_RANGE};
    use vms_motion::{MotionFormat, SourceMotion};
    let clip = |fps: f64| SourceMotion {
        name: "two".into(),
        format: MotionFormat::Csv,
        fps,
        root_pos: vec![[0.0, 0.0, 0.8]; 2],
        root_quat_xyzw: vec![[0.0, 0.0, 0.0, 1.0]; 2],
        joints: vec![0.0; 2 * 23],
        dof: 23,
        joint_map: std::array::from_fn(|i| i),
        contacts: None,
        locator: Locator::Csv {
            quat_cols: [3, 4, 5, 6],
        },
    };
    let path = std::path::Path::new("two.csv");
    for fps in [1e-6, 1e-300, 0.5, 1e9, 1000.5] {
        let e = check_source(path, &mut clip(fps)).unwrap_err().to_string();
        assert!(
            e.contains("two.csv") && e.contains("fps") && e.contains("outside"),
            "{e}"
        );
    }
    for fps in [SOURCE_FPS_RANGE[0], 30.0, 50.0, 120.0, SOURCE_FPS_RANGE[1]] {
        check_source(path, &mut clip(fps)).unwrap_or_else(|e| panic!("{fps}: {e}"));
    }
}

/// An `.npz` of raw members (name, bytes), stored.
fn npz(dir: &std::path::Path, members: &[(&str, Vec<u8>)]) -> std::path::PathBuf {
    use std::io::Write;
    let path = dir.join("hostile.npz");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in members {
        z.start_file(format!("{name}.npy"), opts).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap();
    path
}

/// A version-1 `.npy` member with `header` (padded as numpy pads it) and `data`.
fn npy(header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.as_bytes().to_vec();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(b' ');
    }
    h.push(b'\n');
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend_from_slice(&(h.len() as u16).to_le_bytes());
    v.extend(h);
    v.extend_from_slice(data);
    v
}

fn npz_error(path: &std::path::Path) -> String {
    let e = vms_motion::readers::read_file(path, &vms_motion::ReadOptions::default())
        .expect_err("refused")
        .to_string();
    assert!(e.contains("hostile.npz") && e.contains("field fps"), "{e}");
    e
}

/// Cause 9: a v2 `.npy` header length of 0xffffffff allocated 4 GB before anything was
/// checked; the length is bounded (numpy's 10,000 bytes) before the header is read.
#[test]
fn an_npy_header_longer_than_numpy_reads_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let mut m = b"\x93NUMPY\x02\x00".to_vec();
    m.extend_from_slice(&u32::MAX.to_le_bytes());
    m.extend_from_slice(b"{'descr': '<f8', ");
    let e = npz_error(&npz(dir.path(), &[("fps", m)]));
    assert!(e.contains("npy header of 4294967295 bytes"), "{e}");
}

/// Cause 10: a 4 kB header of 20 nested `{` took more than 20 s of CPU to parse; nesting beyond
/// a plain array's is refused before the parser sees it.
#[test]
fn a_deeply_nested_npy_header_is_refused_before_it_is_parsed() {
    let dir = tempfile::tempdir().unwrap();
    let header = format!("{}{}", "{".repeat(20), "}".repeat(20));
    let t = std::time::Instant::now();
    let e = npz_error(&npz(dir.path(), &[("fps", npy(&header, &[]))]));
    assert!(e.contains("nested 20 deep"), "{e}");
    assert!(t.elapsed().as_secs() < 5, "{:?}", t.elapsed());
}

/// Cause 8: a member whose header declares (20000000, 29) `<f8` (4.6 GB) with a few bytes
/// behind it was inflated into that much memory; the declared size must fit in the member.
#[test]
fn an_npy_member_smaller_than_its_header_declares_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (20000000, 29), }";
    let e = npz_error(&npz(dir.path(), &[("fps", npy(header, &[0; 64]))]));
    assert!(
        e.contains("declares 4640000000 bytes") && e.contains("[20000000, 29]"),
        "{e}"
    );
    // A well-formed member still reads: a 1-element fps with its joint arrays missing next.
    let ok = npy(
        "{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }",
        &30f64.to_le_bytes(),
    );
    let e = vms_motion::readers::read_file(&npz(dir.path(), &[("fps", ok)]), &Default::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("field joint_pos") && e.contains("missing"),
        "{e}"
    );
}

/// Cause 12: `loop -> .` beside one good file imported it with 40 duplicates, and two loops hung
/// the walk; loops are skipped (and said so) and a file reached through a second link is listed
/// once.
#[test]
fn symlink_loops_in_an_import_directory_are_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::write(root.join("good.csv"), "").unwrap();
    std::fs::create_dir(root.join("sub")).unwrap();
    std::fs::write(root.join("sub/inner.csv"), "").unwrap();
    std::os::unix::fs::symlink(".", root.join("a")).unwrap();
    std::os::unix::fs::symlink(".", root.join("b")).unwrap();
    std::os::unix::fs::symlink("sub", root.join("alias")).unwrap();
    std::os::unix::fs::symlink("..", root.join("sub/up")).unwrap();
    let t = std::time::Instant::now();
    let files = vms_motion::import::collect_inputs(&[root.to_path_buf()]).unwrap();
    assert!(t.elapsed().as_secs() < 5, "{:?}", t.elapsed());
    let names: Vec<String> = files
        .iter()
        .map(|p| p.strip_prefix(root).unwrap().display().to_string())
        .collect();
    // `alias/inner.csv` sorts before `sub/inner.csv`: the first way to a file lists it.
    assert_eq!(names, vec!["alias/inner.csv", "good.csv"], "{names:?}");
}

/// Cause 11: a CSV without newlines (200 MB of `0,`) was buffered whole as one record (3.65 GB)
/// before its column count was checked; a line longer than 64 KiB is refused as it is read.
#[test]
fn a_csv_line_longer_than_any_row_is_refused_while_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flat.csv");
    std::fs::write(&path, "0,".repeat(100_000)).unwrap();
    let e = vms_motion::readers::read_file(&path, &vms_motion::ReadOptions::default())
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("flat.csv") && e.contains("longer than 65536 bytes"),
        "{e}"
    );
}
