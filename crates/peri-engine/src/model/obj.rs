//! Wavefront OBJ, the subset face meshes use: `v`, `vt`, `vn`, `f` (triangles, quads and larger
//! polygons, fanned into triangles; `v`, `v/t`, `v//n`, `v/t/n`, negative indices), `o`/`g`/`s`/
//! `usemtl`/`mtllib` accepted and ignored. Parsed from text already in memory: reading the file is
//! the caller's business.

use std::fmt;

use glam::{Vec2, Vec3};

/// A triangle mesh in two levels: **positions**, one per OBJ `v` in file order (what deformation
/// moves, and what feature points name), and **vertices**, one per distinct `v/vt/vn` corner (what
/// rendering draws: a position on a UV seam has several vertices that move together).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Positions, in OBJ order (0-based: OBJ's `v` number − 1).
    pub positions: Vec<Vec3>,
    /// Drawn vertices.
    pub vertices: Vec<Vertex>,
    /// Triangles as indices into `vertices`, counter-clockwise.
    pub triangles: Vec<[u32; 3]>,
}

/// One drawn vertex: a position and, where the file gives them, a texture coordinate and a normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    /// Index into [`Mesh::positions`].
    pub position: u32,
    /// Texture coordinate, `(0, 0)` bottom-left as in OBJ.
    pub uv: Option<Vec2>,
    /// Unit normal.
    pub normal: Option<Vec3>,
}

/// An OBJ error at a 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjError {
    /// 1-based line.
    pub line: usize,
    /// 1-based byte column.
    pub column: usize,
    /// What was expected and found.
    pub message: String,
}

impl fmt::Display for ObjError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for ObjError {}

/// The most vertices (after splitting corners) a face model may have.
pub const MAX_VERTICES: usize = 4_000_000;

/// OBJ text for a mesh, as the face tools write it: `#` lines from `header`, an `o` line, then
/// `v` (model units to 1e-3), `vt` (to 1e-5) and `f p/t p/t p/t` lines, each triangle corner a
/// (position, texture coordinate) pair of 0-based indices. Numbers are as short as they can be:
/// no trailing zeros, never `-0`, so that the same mesh always gives the same bytes.
pub fn write_obj(
    header: &[String],
    object: &str,
    positions: &[[f64; 3]],
    uvs: &[[f64; 2]],
    triangles: &[[(u32, u32); 3]],
) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(positions.len() * 26 + uvs.len() * 18 + triangles.len() * 30);
    for line in header {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "o {object}");
    for p in positions {
        let _ = writeln!(s, "v {} {} {}", obj_number(p[0], 3), obj_number(p[1], 3), obj_number(p[2], 3));
    }
    for t in uvs {
        let _ = writeln!(s, "vt {} {}", obj_number(t[0], 5), obj_number(t[1], 5));
    }
    for t in triangles {
        let [a, b, c] = t.map(|(p, uv)| format!("{}/{}", p + 1, uv + 1));
        let _ = writeln!(s, "f {a} {b} {c}");
    }
    s
}

/// `x` with at most `decimals` decimals, trailing zeros dropped, never `-0`.
pub fn obj_number(x: f64, decimals: usize) -> String {
    let mut s = format!("{x:.decimals$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if s == "-0" { "0".to_string() } else { s }
}

/// Parses OBJ text.
pub fn parse_obj(text: &str) -> Result<Mesh, ObjError> {
    let mut v: Vec<Vec3> = Vec::new();
    let mut vt: Vec<Vec2> = Vec::new();
    let mut vn: Vec<Vec3> = Vec::new();
    let mut corners: std::collections::HashMap<(u32, u32, u32), u32> = std::collections::HashMap::new();
    let mut vertices: Vec<Vertex> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let content = raw.split('#').next().unwrap_or("");
        let mut tokens = tokens(content);
        let Some((_, keyword)) = tokens.next() else { continue };
        let err = |column: usize, message: String| ObjError { line, column, message };
        let mut numbers = |count: usize, what: &str| -> Result<Vec<f32>, ObjError> {
            let mut out = Vec::with_capacity(count);
            for k in 0..count {
                let (col, t) = tokens
                    .next()
                    .ok_or_else(|| err(content.len() + 1, format!("expected {count} numbers for {what}, found {k}")))?;
                let x: f32 = t
                    .parse()
                    .ok()
                    .filter(|x: &f32| x.is_finite())
                    .ok_or_else(|| err(col, format!("expected a number for {what}, found '{t}'")))?;
                out.push(x);
            }
            Ok(out)
        };
        match keyword {
            "v" => {
                let p = numbers(3, "a vertex")?;
                v.push(Vec3::new(p[0], p[1], p[2]));
            }
            "vt" => {
                let p = numbers(2, "a texture coordinate")?;
                vt.push(Vec2::new(p[0], p[1]));
            }
            "vn" => {
                let p = numbers(3, "a normal")?;
                vn.push(Vec3::new(p[0], p[1], p[2]).normalize_or_zero());
            }
            "f" => {
                let mut face: Vec<u32> = Vec::new();
                for (col, t) in tokens {
                    let mut parts = t.split('/');
                    let resolve = |s: Option<&str>, len: usize, what: &str| -> Result<Option<u32>, ObjError> {
                        match s {
                            None | Some("") => Ok(None),
                            Some(s) => {
                                let i: i64 =
                                    s.parse().map_err(|_| err(col, format!("expected a {what} index, found '{s}'")))?;
                                let idx = if i > 0 { i - 1 } else { len as i64 + i };
                                if i == 0 || idx < 0 || idx >= len as i64 {
                                    return Err(err(col, format!("expected a {what} index in 1..={len}, found {i}")));
                                }
                                Ok(Some(idx as u32))
                            }
                        }
                    };
                    let pi = resolve(parts.next(), v.len(), "vertex")?
                        .ok_or_else(|| err(col, format!("expected a vertex index, found '{t}'")))?;
                    let ti = resolve(parts.next(), vt.len(), "texture coordinate")?;
                    let ni = resolve(parts.next(), vn.len(), "normal")?;
                    let key = (pi, ti.unwrap_or(u32::MAX), ni.unwrap_or(u32::MAX));
                    let next = vertices.len() as u32;
                    let id = *corners.entry(key).or_insert(next);
                    if id == next {
                        if vertices.len() >= MAX_VERTICES {
                            return Err(err(col, format!("expected at most {MAX_VERTICES} vertices, found more")));
                        }
                        let uv = ti.map(|i| vt[i as usize]);
                        vertices.push(Vertex { position: pi, uv, normal: ni.map(|i| vn[i as usize]) });
                    }
                    face.push(id);
                }
                if face.len() < 3 {
                    return Err(err(1, format!("expected a face of 3 or more corners, found {}", face.len())));
                }
                for k in 1..face.len() - 1 {
                    triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
            "o" | "g" | "s" | "usemtl" | "mtllib" | "l" | "p" => {}
            other => {
                return Err(err(
                    1,
                    format!("expected an OBJ statement (v, vt, vn, f, o, g, s, usemtl, mtllib), found '{other}'"),
                ));
            }
        }
    }
    if v.len() > MAX_VERTICES {
        return Err(ObjError {
            line: 1,
            column: 1,
            message: format!("expected at most {MAX_VERTICES} positions, found {}", v.len()),
        });
    }
    Ok(Mesh { positions: v, vertices, triangles })
}

/// Whitespace-separated tokens with their 1-based byte columns.
fn tokens(line: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut pos = 0;
    std::iter::from_fn(move || {
        let rest = &line[pos..];
        let start = pos + rest.find(|c: char| !c.is_whitespace())?;
        let len = line[start..].find(char::is_whitespace).unwrap_or(line.len() - start);
        pos = start + len;
        Some((start + 1, &line[start..start + len]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_obj_numbers_are_short_and_never_negative_zero() {
        assert_eq!(obj_number(1.5, 3), "1.5");
        assert_eq!(obj_number(-0.0001, 3), "0");
        assert_eq!(obj_number(2.0, 3), "2");
        assert_eq!(obj_number(100.0, 3), "100");
        assert_eq!(obj_number(-1.23456, 3), "-1.235");
    }

    #[test]
    fn a_written_obj_parses_back() {
        let text = write_obj(
            &["a test".to_string()],
            "quad",
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, -0.0004]],
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
            &[[(0, 0), (1, 1), (2, 2)]],
        );
        assert!(text.starts_with("# a test\no quad\nv 0 0 0\n"), "{text}");
        let mesh = parse_obj(&text).unwrap();
        assert_eq!((mesh.positions.len(), mesh.triangles.len()), (3, 1));
    }

    #[test]
    fn a_quad_with_uvs_and_normals_becomes_two_triangles() {
        let text = "# a quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 2\n\
                    o face\nf 1/1/1 2/2/1 3/3/1 4/4/1\n";
        let m = parse_obj(text).unwrap();
        assert_eq!((m.positions.len(), m.vertices.len()), (4, 4));
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.vertices[2].uv, Some(Vec2::new(1.0, 1.0)));
        assert_eq!(m.vertices[0].normal, Some(Vec3::Z));
    }

    #[test]
    fn negative_indices_and_shared_corners() {
        let m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf -4 -3 -2\nf 2 4 3\n").unwrap();
        assert_eq!((m.positions.len(), m.vertices.len()), (4, 4));
        assert_eq!(m.triangles, vec![[0, 1, 2], [1, 3, 2]]);
        assert!(m.vertices.iter().all(|v| v.uv.is_none() && v.normal.is_none()));
        // A position on a UV seam: two vertices, one position.
        let seam =
            parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0.5 0\nf 1/1 2/2 3/3\nf 1/4 3/3 2/2\n")
                .unwrap();
        assert_eq!((seam.positions.len(), seam.vertices.len()), (3, 4));
        assert_eq!(seam.vertices[3].position, 0);
    }

    #[test]
    fn errors_say_where() {
        let e = parse_obj("v 0 0 0\nv 1 x 0\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 5));
        assert!(e.message.contains("found 'x'"), "{e}");
        let e = parse_obj("v 0 0 0\nf 1 2 3\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 5));
        assert!(e.message.contains("1..=1"), "{e}");
        assert_eq!(parse_obj("v 0 0 0\nf 1 1\n").unwrap_err().line, 2);
        assert!(parse_obj("vp 1 2\n").unwrap_err().message.contains("'vp'"));
        assert!(parse_obj("v 1 2\n").unwrap_err().message.contains("expected 3 numbers"));
    }
}
