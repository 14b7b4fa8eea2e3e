//! PLY (3 encodings, float32/float64, extra properties) and XYZ output hold
//! the same points as each other and as the LAS output for the same seed.

mod gen_common;

use std::path::Path;

use gen_common::*;

/// A tiny PLY reader for the layouts the generator writes: returns the
/// property names and every vertex's values as f64.
fn read_ply(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("end_header")
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let mut lines = header.lines();
    assert_eq!(lines.next(), Some("ply"));
    let format = lines.next().unwrap().to_string();
    let mut count = 0usize;
    let mut props: Vec<(String, String)> = Vec::new();
    for l in lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w.as_slice() {
            ["element", "vertex", n] => count = n.parse().unwrap(),
            ["property", t, name] => props.push((t.to_string(), name.to_string())),
            _ => {}
        }
    }
    let body = &bytes[end..];
    let mut rows = Vec::with_capacity(count);
    if format == "format ascii 1.0" {
        let text = std::str::from_utf8(body).unwrap();
        for l in text.lines() {
            let row: Vec<f64> = l
                .split(' ')
                .zip(&props)
                .map(|(v, (t, _))| match t.as_str() {
                    "float" => f64::from(v.parse::<f32>().unwrap()),
                    _ => v.parse::<f64>().unwrap(),
                })
                .collect();
            assert_eq!(row.len(), props.len());
            rows.push(row);
        }
    } else {
        let be = format == "format binary_big_endian 1.0";
        assert!(
            be || format == "format binary_little_endian 1.0",
            "{format}"
        );
        let mut o = 0usize;
        for _ in 0..count {
            let mut row = Vec::new();
            for (t, _) in &props {
                let n = match t.as_str() {
                    "double" => 8,
                    "float" => 4,
                    "ushort" => 2,
                    "uchar" => 1,
                    other => panic!("unexpected type {other}"),
                };
                let mut b = body[o..o + n].to_vec();
                if be {
                    b.reverse();
                }
                o += n;
                row.push(match t.as_str() {
                    "double" => f64::from_le_bytes(b.try_into().unwrap()),
                    "float" => f64::from(f32::from_le_bytes(b.try_into().unwrap())),
                    "ushort" => f64::from(u16::from_le_bytes(b.try_into().unwrap())),
                    _ => f64::from(b[0]),
                });
            }
            rows.push(row);
        }
        assert_eq!(o, body.len(), "no trailing bytes");
    }
    assert_eq!(rows.len(), count);
    (props.into_iter().map(|p| p.1).collect(), rows)
}

#[test]
fn ply_encodings_and_xyz_agree() {
    let dir = tempfile::tempdir().unwrap();
    let n = 20_000u64;
    let common = ["--noise", "0.05", "--outliers", "0.01", "--seed", "11"];
    let extra = "normals,intensity,color,class";
    let mut all = Vec::new();
    for enc in ["binary-little-endian", "binary-big-endian", "ascii"] {
        let p = dir.path().join(format!("{enc}.ply"));
        let mut args = common.to_vec();
        args.extend([
            "--ply-encoding",
            enc,
            "--ply-type",
            "float64",
            "--ply-extra",
            extra,
        ]);
        cloud(&p, "l_bracket", n, &args);
        let (names, rows) = read_ply(&p);
        assert_eq!(
            names,
            [
                "x",
                "y",
                "z",
                "nx",
                "ny",
                "nz",
                "intensity",
                "red",
                "green",
                "blue",
                "class"
            ]
        );
        all.push(rows);
    }
    // little/big endian and ascii (shortest round-trip floats) hold the same values
    for k in 1..3 {
        assert_eq!(all[k].len(), all[0].len());
        for (i, (a, b)) in all[0].iter().zip(&all[k]).enumerate() {
            assert!(a == b, "encoding {k}, vertex {i}: {a:?} != {b:?}");
        }
    }
    let rows = &all[0];
    // normals are unit vectors on surface points, zero on outliers (class 7)
    let outliers = rows.iter().filter(|r| r[10] == 7.0).count();
    assert_eq!(outliers, 200);
    for r in rows {
        let len = (r[3] * r[3] + r[4] * r[4] + r[5] * r[5]).sqrt();
        if r[10] == 7.0 {
            assert_eq!(len, 0.0);
        } else {
            assert!((len - 1.0).abs() < 1e-5);
        }
    }

    // float32 PLY, XYZ text and LAS: the same points to their precision
    let p32 = dir.path().join("f32.ply");
    let mut args = common.to_vec();
    args.extend(["--ply-type", "float32"]);
    cloud(&p32, "l_bracket", n, &args);
    let (names, r32) = read_ply(&p32);
    assert_eq!(names, ["x", "y", "z"]);
    let xyz = dir.path().join("c.xyz");
    cloud(&xyz, "l_bracket", n, &common);
    let text = std::fs::read_to_string(&xyz).unwrap();
    let rx: Vec<Vec<f64>> = text
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    // comma-separated with a header line: the same numbers
    let csv = dir.path().join("c.csv");
    let mut args = common.to_vec();
    args.extend(["--xyz-comma", "--xyz-header"]);
    cloud(&csv, "l_bracket", n, &args);
    let text_csv = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text_csv.lines();
    assert_eq!(lines.next(), Some("x,y,z"));
    let rc: Vec<String> = lines.map(|l| l.replace(',', " ")).collect();
    let rt: Vec<&str> = text.lines().collect();
    assert_eq!(rc, rt);
    let las = dir.path().join("c.las");
    cloud(&las, "l_bracket", n, &common);
    let (_, rl) = read_las(&las);
    assert_eq!(
        (r32.len(), rx.len(), rl.len()),
        (n as usize, n as usize, n as usize)
    );
    for i in 0..n as usize {
        for k in 0..3 {
            let v = rows[i][k];
            assert!((r32[i][k] - v).abs() < 1e-5, "float32 {i} {k}");
            assert!((rx[i][k] - v).abs() <= 0.5e-6 + 1e-12, "xyz {i} {k}");
            assert!((rl[i].xyz[k] - v).abs() <= 0.5e-4 + 1e-9, "las {i} {k}");
        }
    }
}

#[test]
fn plyfile_reads_the_ply_output() {
    let python = std::env::var("XSECT_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = std::process::Command::new(&python)
        .args(["-c", "import plyfile, numpy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        println!("SKIP: {python} lacks plyfile/numpy (set XSECT_PYTHON)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for enc in ["binary-little-endian", "binary-big-endian", "ascii"] {
        let p = dir.path().join("p.ply");
        cloud(
            &p,
            "torus",
            3000,
            &[
                "--ply-encoding",
                enc,
                "--ply-extra",
                "normals,class",
                "--seed",
                "2",
            ],
        );
        let (_, rows) = read_ply(&p);
        let script = format!(
            "import plyfile, numpy as np\n\
             v = plyfile.PlyData.read({:?})['vertex']\n\
             print(len(v), repr(float(np.sum(np.asarray(v['x'], dtype=np.float64)))), int(np.sum(v['class'])))",
            p.to_string_lossy()
        );
        let out = std::process::Command::new(&python)
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let s = String::from_utf8(out.stdout).unwrap();
        let w: Vec<&str> = s.split_whitespace().collect();
        assert_eq!(w[0].parse::<usize>().unwrap(), 3000);
        let sum_x: f64 = rows.iter().map(|r| r[0]).sum();
        assert!((w[1].parse::<f64>().unwrap() - sum_x).abs() < 1e-6, "{enc}");
        assert_eq!(w[2].parse::<usize>().unwrap(), 3000, "all class 1");
    }
}
