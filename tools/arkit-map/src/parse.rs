//! The input formats: Wavefront OBJ (`v`, `f` and `g` lines), MakeHuman `.target` files and, of an
//! MPFB2 rig definition (`rig.*.json`), where a bone's head is placed. Malformed input is an error
//! naming `file:line`, never a panic.

use std::collections::BTreeMap;
use std::fmt;

/// A malformed line: which file, which line (from 1), and what is wrong with it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// The file's name as given to the parser.
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// What was wrong.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

impl std::error::Error for ParseError {}

/// One polygon of an OBJ file: its group (an index into [`Obj::groups`]) and its vertices (0-based).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjFace {
    /// Index into [`Obj::groups`].
    pub group: usize,
    /// 0-based position indices, in the file's order.
    pub vertices: Vec<usize>,
}

/// The parts of an OBJ file this tool needs: positions in `v` order, polygons and group names.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obj {
    /// One per `v` line, in file order: the order `.target` files index.
    pub positions: Vec<[f64; 3]>,
    /// One per `f` line.
    pub faces: Vec<ObjFace>,
    /// Group names (`g` lines) in order of first use; faces before any `g` are in group `""`.
    pub groups: Vec<String>,
}

fn parse_f64(file: &str, line: usize, token: Option<&str>, what: &str) -> Result<f64, ParseError> {
    let err = |message: String| ParseError { file: file.to_string(), line, message };
    let token = token.ok_or_else(|| err(format!("missing {what}")))?;
    let value: f64 = token.parse().map_err(|_| err(format!("{what} `{token}` is not a number")))?;
    if value.is_finite() { Ok(value) } else { Err(err(format!("{what} `{token}` is not finite"))) }
}

/// Parses an OBJ text. Only `v`, `f` and `g` lines are read; everything else is skipped.
pub fn parse_obj(file: &str, text: &str) -> Result<Obj, ParseError> {
    let mut obj = Obj::default();
    let mut group_ids: BTreeMap<String, usize> = BTreeMap::new();
    let mut group: Option<usize> = None;
    // Faces are checked against the vertex count at the end: OBJ lets a face come before its vertices.
    let mut face_lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let err = |message: String| ParseError { file: file.to_string(), line, message };
        let mut tokens = raw.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let x = parse_f64(file, line, tokens.next(), "x")?;
                let y = parse_f64(file, line, tokens.next(), "y")?;
                let z = parse_f64(file, line, tokens.next(), "z")?;
                obj.positions.push([x, y, z]);
            }
            Some("g") => {
                let name = tokens.collect::<Vec<_>>().join(" ");
                let next = group_ids.len();
                let id = *group_ids.entry(name.clone()).or_insert(next);
                if id == obj.groups.len() {
                    obj.groups.push(name);
                }
                group = Some(id);
            }
            Some("f") => {
                let g = match group {
                    Some(g) => g,
                    None => {
                        let next = group_ids.len();
                        let id = *group_ids.entry(String::new()).or_insert(next);
                        if id == obj.groups.len() {
                            obj.groups.push(String::new());
                        }
                        group = Some(id);
                        id
                    }
                };
                let mut vertices = Vec::new();
                for token in tokens {
                    let index = token.split('/').next().unwrap_or("");
                    let n: i64 = index.parse().map_err(|_| err(format!("face vertex `{token}` is not an index")))?;
                    let zero_based = if n > 0 {
                        n - 1
                    } else if n < 0 {
                        obj.positions.len() as i64 + n
                    } else {
                        return Err(err("face vertex index 0 (OBJ indices start at 1)".to_string()));
                    };
                    if zero_based < 0 {
                        return Err(err(format!("face vertex `{token}` points before the first vertex")));
                    }
                    vertices.push(zero_based as usize);
                }
                if vertices.len() < 3 {
                    return Err(err(format!("a face needs at least 3 vertices, this one has {}", vertices.len())));
                }
                face_lines.push(line);
                obj.faces.push(ObjFace { group: g, vertices });
            }
            _ => {}
        }
    }
    let count = obj.positions.len();
    for (face, &line) in obj.faces.iter().zip(&face_lines) {
        if let Some(&bad) = face.vertices.iter().find(|&&v| v >= count) {
            return Err(ParseError {
                file: file.to_string(),
                line,
                message: format!("face vertex {} is past the last vertex ({count})", bad + 1),
            });
        }
    }
    Ok(obj)
}

/// Parses a MakeHuman `.target` text: one `vertex_index dx dy dz` per line (0-based index into the
/// OBJ's `v` lines), the displacement at weight 1. Blank lines and `#` comments are skipped.
/// Returns the displacements sorted by vertex.
pub fn parse_target(file: &str, text: &str, vertex_count: usize) -> Result<Vec<(usize, [f64; 3])>, ParseError> {
    let mut out: BTreeMap<usize, [f64; 3]> = BTreeMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let err = |message: String| ParseError { file: file.to_string(), line, message };
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let mut tokens = trimmed.split_whitespace();
        let index_token = tokens.next().unwrap_or("");
        let index: usize =
            index_token.parse().map_err(|_| err(format!("vertex index `{index_token}` is not a whole number")))?;
        if index >= vertex_count {
            return Err(err(format!("vertex {index} is past the mesh's {vertex_count} vertices")));
        }
        let dx = parse_f64(file, line, tokens.next(), "dx")?;
        let dy = parse_f64(file, line, tokens.next(), "dy")?;
        let dz = parse_f64(file, line, tokens.next(), "dz")?;
        if let Some(extra) = tokens.next() {
            return Err(err(format!("unexpected `{extra}` after dx dy dz")));
        }
        if out.insert(index, [dx, dy, dz]).is_some() {
            return Err(err(format!("vertex {index} is listed twice")));
        }
    }
    Ok(out.into_iter().collect())
}

/// The joint cube that places the head of `bone` in an MPFB2 rig definition (`rig.default.json`: a
/// JSON object of bones, each `"head": {"cube_name": …, "strategy": "CUBE", …}`): the name of the
/// base mesh's helper group whose centre the rig puts the bone's head at. This reads only that much
/// of the file, by the nesting of its braces (the rig files hold no braces inside strings); a head
/// placed by another strategy (a vertex, a mean of vertices) is an error.
pub fn rig_head_cube(file: &str, text: &str, bone: &str) -> Result<String, ParseError> {
    let err = |line: usize, message: String| ParseError { file: file.to_string(), line, message };
    let key = |raw: &str| -> Option<String> {
        let rest = raw.trim().strip_prefix('"')?;
        let (name, after) = rest.split_once('"')?;
        after.trim_start().starts_with(':').then(|| name.to_string())
    };
    let string_value = |raw: &str| -> Option<String> {
        let (_, value) = raw.split_once(':')?;
        let value = value.trim().trim_end_matches(',').trim();
        Some(value.strip_prefix('"')?.strip_suffix('"')?.to_string())
    };
    // Depth before each line: 1 inside the top object, 2 inside a bone, 3 inside its head.
    let (mut depth, mut in_bone, mut in_head) = (0usize, false, false);
    let (mut cube, mut strategy, mut head_line) = (None, None, None);
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        match (depth, key(raw)) {
            (1, Some(name)) => in_bone = name == bone,
            (2, Some(name)) if in_bone => {
                in_head = name == "head";
                if in_head {
                    head_line = Some(line);
                }
            }
            (3, Some(name)) if in_bone && in_head => match name.as_str() {
                "cube_name" => cube = string_value(raw),
                "strategy" => strategy = string_value(raw),
                _ => {}
            },
            _ => {}
        }
        for c in raw.chars() {
            match c {
                '{' => depth += 1,
                '}' => depth = depth.checked_sub(1).ok_or_else(|| err(line, "unbalanced `}`".to_string()))?,
                _ => {}
            }
        }
        if depth < 3 {
            in_head = false;
        }
        if depth < 2 {
            in_bone = false;
        }
    }
    let Some(head_line) = head_line else {
        return Err(err(text.lines().count(), format!("no bone `{bone}` with a head")));
    };
    match (strategy.as_deref(), cube) {
        (Some("CUBE"), Some(cube)) => Ok(cube),
        (other, _) => Err(err(
            head_line,
            format!(
                "bone `{bone}`'s head is placed by strategy {other:?}, not by a joint cube (`CUBE` with a `cube_name`)"
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_reads_positions_faces_and_groups() {
        let text = "# c\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\ng body\nf 3 2 -3\ng eye\nf 1 2 3\ng body\nf 1 2 3\n";
        let obj = parse_obj("t.obj", text).unwrap();
        assert_eq!(obj.positions, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        assert_eq!(obj.groups, vec!["", "body", "eye"]);
        assert_eq!(obj.faces[0], ObjFace { group: 0, vertices: vec![0, 1, 2] });
        assert_eq!(obj.faces[1], ObjFace { group: 1, vertices: vec![2, 1, 0] });
        assert_eq!(obj.faces[2].group, 2);
        assert_eq!(obj.faces[3].group, 1);
    }

    #[test]
    fn obj_errors_name_the_line() {
        let bad = |text: &str| parse_obj("m.obj", text).unwrap_err().to_string();
        assert_eq!(bad("v 0 0 0\nv 1 x 0\n"), "m.obj:2: y `x` is not a number");
        assert_eq!(bad("v 0 0\n"), "m.obj:1: missing z");
        assert_eq!(bad("v 0 0 0\nf 1 2 0\n"), "m.obj:2: face vertex index 0 (OBJ indices start at 1)");
        assert_eq!(bad("v 0 0 0\nf 1 2 3\n"), "m.obj:2: face vertex 2 is past the last vertex (1)");
        assert_eq!(bad("v 0 0 0\nf 1 1\n"), "m.obj:2: a face needs at least 3 vertices, this one has 2");
        assert_eq!(bad("v 0 0 0\nf 1 -5 1\n"), "m.obj:2: face vertex `-5` points before the first vertex");
        assert_eq!(bad("v 0 0 inf\n"), "m.obj:1: z `inf` is not finite");
    }

    #[test]
    fn target_lines_and_errors() {
        let t = parse_target("a.target", "# x\n2 0 -.001 0.5\n\n0 1 2 3\n", 3).unwrap();
        assert_eq!(t, vec![(0, [1.0, 2.0, 3.0]), (2, [0.0, -0.001, 0.5])]);
        let bad = |text: &str| parse_target("a.target", text, 3).unwrap_err().to_string();
        assert_eq!(bad("0 1 2 3\n3 0 0 0\n"), "a.target:2: vertex 3 is past the mesh's 3 vertices");
        assert_eq!(bad("-1 0 0 0\n"), "a.target:1: vertex index `-1` is not a whole number");
        assert_eq!(bad("1 0 0\n"), "a.target:1: missing dz");
        assert_eq!(bad("1 0 0 0 0\n"), "a.target:1: unexpected `0` after dx dy dz");
        assert_eq!(bad("1 0 0 0\n1 0 0 0\n"), "a.target:2: vertex 1 is listed twice");
    }

    #[test]
    fn rig_head_cube_reads_the_bone_s_head() {
        let text = r#"{
    "head": {
        "head": {
            "cube_name": "joint-head",
            "strategy": "CUBE"
        },
        "tail": { "cube_name": "joint-head-2", "strategy": "CUBE" }
    },
    "jaw": {
        "parent": "head",
        "tail": {
            "cube_name": "joint-chin",
            "strategy": "CUBE"
        },
        "head": {
            "cube_name": "joint-mouth",
            "default_position": [
                0.0,
                -0.05
            ],
            "strategy": "CUBE"
        }
    },
    "tongue00": {
        "head": {
            "strategy": "VERTEX",
            "vertex_index": 991
        }
    }
}
"#;
        assert_eq!(rig_head_cube("r.json", text, "jaw").unwrap(), "joint-mouth");
        assert_eq!(rig_head_cube("r.json", text, "head").unwrap(), "joint-head");
        let bad = |bone: &str| rig_head_cube("r.json", text, bone).unwrap_err().to_string();
        assert_eq!(
            bad("tongue00"),
            "r.json:25: bone `tongue00`'s head is placed by strategy Some(\"VERTEX\"), not by a joint cube (`CUBE` with a `cube_name`)"
        );
        assert_eq!(bad("spine"), "r.json:30: no bone `spine` with a head");
        assert_eq!(rig_head_cube("r.json", "}\n", "jaw").unwrap_err().to_string(), "r.json:1: unbalanced `}`");
    }
}
