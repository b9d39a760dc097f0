//! Mesh queries the feature point rules use: edge loops of a quad mesh, the x = 0 profile, a ray cast
//! from the front, and the least-squares rotation of a point set.

use crate::parse::Obj;
use std::collections::BTreeMap;

/// A 3-vector.
pub type V3 = [f64; 3];

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// The OBJ's positions with the connectivity of one group of its faces (the skin, `body`).
#[derive(Debug)]
pub struct Mesh {
    /// All positions, in `v` order.
    pub positions: Vec<V3>,
    /// Per vertex: its neighbours along the group's edges, sorted.
    pub neighbours: Vec<Vec<usize>>,
    /// The group's polygons.
    pub faces: Vec<Vec<usize>>,
    /// Per vertex: the indices into `faces` of the polygons around it.
    pub vertex_faces: Vec<Vec<usize>>,
    /// Every group's vertices (sorted), by group name.
    pub group_vertices: BTreeMap<String, Vec<usize>>,
}

impl Mesh {
    /// Connectivity from the faces of group `surface`.
    pub fn new(obj: &Obj, surface: &str) -> Mesh {
        let n = obj.positions.len();
        let mut neighbours = vec![Vec::new(); n];
        let mut faces = Vec::new();
        let mut vertex_faces = vec![Vec::new(); n];
        let mut group_vertices: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        for face in &obj.faces {
            let name = &obj.groups[face.group];
            group_vertices.entry(name.clone()).or_default().extend(face.vertices.iter().copied());
            if name != surface {
                continue;
            }
            let k = face.vertices.len();
            for i in 0..k {
                let (a, b) = (face.vertices[i], face.vertices[(i + 1) % k]);
                neighbours[a].push(b);
                neighbours[b].push(a);
                vertex_faces[a].push(faces.len());
            }
            faces.push(face.vertices.clone());
        }
        for list in neighbours.iter_mut().chain(vertex_faces.iter_mut()).chain(group_vertices.values_mut()) {
            list.sort_unstable();
            list.dedup();
        }
        Mesh { positions: obj.positions.clone(), neighbours, faces, vertex_faces, group_vertices }
    }

    /// Position of vertex `v`.
    pub fn p(&self, v: usize) -> V3 {
        self.positions[v]
    }

    /// Whether `v` is on the surface group.
    pub fn on_surface(&self, v: usize) -> bool {
        !self.vertex_faces[v].is_empty()
    }

    /// The edge that continues `a → b` straight through `b` in a quad mesh: at a vertex with four
    /// edges, the one sharing no polygon with `a → b`. `None` where `b` has another valence.
    pub fn continue_edge(&self, a: usize, b: usize) -> Option<usize> {
        if self.neighbours[b].len() != 4 {
            return None;
        }
        let beside: Vec<usize> = self.vertex_faces[b]
            .iter()
            .filter(|&&f| self.faces[f].contains(&a))
            .flat_map(|&f| self.faces[f].iter().copied())
            .collect();
        let mut rest = self.neighbours[b].iter().copied().filter(|c| !beside.contains(c));
        match (rest.next(), rest.next()) {
            (Some(c), None) => Some(c),
            _ => None,
        }
    }

    /// The closed edge loop that starts along `v → first`, or `None` if it does not close within
    /// `max` vertices or meets a vertex that is not of valence 4.
    pub fn closed_loop(&self, v: usize, first: usize, max: usize) -> Option<Vec<usize>> {
        let mut path = vec![v, first];
        while path.len() <= max {
            let c = self.continue_edge(path[path.len() - 2], path[path.len() - 1])?;
            if c == v {
                return Some(path);
            }
            if path.contains(&c) {
                return None;
            }
            path.push(c);
        }
        None
    }

    /// The closed edge loop through `v` that leaves it along its neighbour of largest x (a ring
    /// around an opening, for a vertex above or below it). Ties go to the smaller vertex id.
    pub fn ring_through(&self, v: usize) -> Option<Vec<usize>> {
        let first = *self.neighbours[v]
            .iter()
            .max_by(|&&a, &&b| self.p(a)[0].total_cmp(&self.p(b)[0]).then_with(|| b.cmp(&a)))?;
        self.closed_loop(v, first, 2000)
    }

    /// The surface's vertices with |x| ≤ `tol` that neighbour `v`.
    pub fn midline_neighbours(&self, v: usize, tol: f64) -> Vec<usize> {
        self.neighbours[v].iter().copied().filter(|&n| self.p(n)[0].abs() <= tol).collect()
    }

    /// Casts a ray from the front (+z) at `(x, y)` onto the surface's polygons (fan-triangulated);
    /// returns the frontmost hit's polygon vertex of largest barycentric weight, or `None`.
    pub fn front_vertex(&self, x: f64, y: f64) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        for face in &self.faces {
            for k in 1..face.len() - 1 {
                let ids = [face[0], face[k], face[k + 1]];
                let [a, b, c] = ids.map(|i| self.p(i));
                let d = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
                if d.abs() < 1e-15 {
                    continue;
                }
                let u = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / d;
                let w = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / d;
                if u < 0.0 || w < 0.0 || u + w > 1.0 {
                    continue;
                }
                let z = a[2] + u * (b[2] - a[2]) + w * (c[2] - a[2]);
                if best.is_none_or(|(bz, _)| z > bz) {
                    let weights = [1.0 - u - w, u, w];
                    let mut pick = 0;
                    for j in 1..3 {
                        if weights[j] > weights[pick] {
                            pick = j;
                        }
                    }
                    best = Some((z, ids[pick]));
                }
            }
        }
        best.map(|(_, v)| v)
    }
}

/// The rotation R (row-major) that best maps the offsets `from` onto `to` (Horn's quaternion
/// method: the eigenvector of the largest eigenvalue of his 4×4 matrix, by Jacobi rotations).
pub fn fit_rotation(from: &[V3], to: &[V3]) -> [[f64; 3]; 3] {
    let mut s = [[0.0; 3]; 3];
    for (a, b) in from.iter().zip(to) {
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += a[i] * b[j];
            }
        }
    }
    let (sxx, sxy, sxz) = (s[0][0], s[0][1], s[0][2]);
    let (syx, syy, syz) = (s[1][0], s[1][1], s[1][2]);
    let (szx, szy, szz) = (s[2][0], s[2][1], s[2][2]);
    let mut n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let mut vecs = [[0.0; 4]; 4];
    for (i, row) in vecs.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..100 {
        let mut off = 0.0;
        for (i, row) in n.iter().enumerate() {
            for (j, value) in row.iter().enumerate() {
                if i != j {
                    off += value * value;
                }
            }
        }
        if off < 1e-30 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if n[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (n[q][q] - n[p][p]) / (2.0 * n[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * c;
                for row in n.iter_mut() {
                    let (a, b) = (row[p], row[q]);
                    row[p] = c * a - sn * b;
                    row[q] = sn * a + c * b;
                }
                let (row_p, row_q) = (n[p], n[q]);
                for k in 0..4 {
                    n[p][k] = c * row_p[k] - sn * row_q[k];
                    n[q][k] = sn * row_p[k] + c * row_q[k];
                }
                for row in vecs.iter_mut() {
                    let (a, b) = (row[p], row[q]);
                    row[p] = c * a - sn * b;
                    row[q] = sn * a + c * b;
                }
            }
        }
    }
    let mut k = 0;
    for i in 1..4 {
        if n[i][i] > n[k][k] {
            k = i;
        }
    }
    let q = [vecs[0][k], vecs[1][k], vecs[2][k], vecs[3][k]];
    let len = (q.iter().map(|x| x * x).sum::<f64>()).sqrt();
    let [w, x, y, z] = q.map(|c| c / len);
    [
        [w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ]
}

/// `m · v`.
pub fn apply(m: &[[f64; 3]; 3], v: V3) -> V3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::parse_obj;

    /// A 4×4 grid of quads (5×5 vertices) in the plane z = 0.
    fn grid() -> Mesh {
        let mut text = String::new();
        for j in 0..5 {
            for i in 0..5 {
                text.push_str(&format!("v {} {} 0\n", i as f64 - 2.0, j as f64 - 2.0));
            }
        }
        text.push_str("g body\n");
        for j in 0..4 {
            for i in 0..4 {
                let v = |a: usize, b: usize| (j + b) * 5 + i + a + 1;
                text.push_str(&format!("f {} {} {} {}\n", v(0, 0), v(1, 0), v(1, 1), v(0, 1)));
            }
        }
        Mesh::new(&parse_obj("grid.obj", &text).unwrap(), "body")
    }

    #[test]
    fn edge_loops_go_straight_through_valence_four() {
        let m = grid();
        // Vertex 12 is the centre (0, 0); 11 is (-1, 0), so 11 → 12 continues to 13 (1, 0).
        assert_eq!(m.continue_edge(11, 12), Some(13));
        assert_eq!(m.continue_edge(7, 12), Some(17));
        // A border vertex has valence 3: no continuation, so no closed loop on an open grid.
        assert_eq!(m.continue_edge(12, 13), Some(14));
        assert_eq!(m.continue_edge(13, 14), None);
        assert_eq!(m.ring_through(12), None);
        assert_eq!(m.midline_neighbours(12, 1e-9), vec![7, 17]);
    }

    #[test]
    fn the_front_ray_finds_the_nearest_corner_of_the_hit_polygon() {
        let m = grid();
        assert_eq!(m.front_vertex(0.1, -0.2), Some(12));
        assert_eq!(m.front_vertex(1.9, 1.8), Some(24));
        assert_eq!(m.front_vertex(5.0, 0.0), None);
    }

    #[test]
    fn rotation_fit_recovers_a_known_rotation() {
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        // 0.3 rad about y: +z turns toward +x.
        let r = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]];
        let pts = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, -0.3, 0.8]];
        let moved: Vec<V3> = pts.iter().map(|&p| apply(&r, p)).collect();
        let fit = fit_rotation(&pts, &moved);
        for i in 0..3 {
            for j in 0..3 {
                assert!((fit[i][j] - r[i][j]).abs() < 1e-9, "{fit:?}");
            }
        }
        let identity = fit_rotation(&pts, &pts);
        assert!((identity[0][0] - 1.0).abs() < 1e-12 && identity[0][2].abs() < 1e-12);
    }
}
