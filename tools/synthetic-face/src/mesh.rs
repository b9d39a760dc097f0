//! The mesh: the head as one grid of rows (`t`) and columns (`ψ`) of [`design::surface`], cut along
//! the eye line and the lip line, plus the parts behind the cuts (eyeballs, lid margins, the inner
//! lips, teeth, tongue and the mouth cavity), and what the manifest says about them: feature
//! points, regions and the rig's position lists.
//!
//! The cuts are rows of the grid whose positions are duplicated between two corner columns: the
//! cells above use one copy, the cells below the other. The mouth's copies stay together (the lips
//! touch in the neutral face); the eyes' copies are pulled apart into the opening of [`Lens`], and
//! the rows above and below give way linearly over [`EYE_WARP`] so that no cell folds.

use fap_codec::FeaturePoint;

use crate::design::{
    EYE_R, KAPPA, Lens, PSI_EAR, SIDES, T_BOTTOM, T_CROWN, T_TOP, X_EYE, X_MOUTH, Y_EAR, Y_EYE, Y_MOUTH, Y_NOSE_BASE,
    column_x, eyeball_centre, psi_at, surface, texel_of,
};
use crate::dmath::{cos, sin};

/// How far above and below the eye line the rows make room for the opening.
const EYE_WARP: f64 = 1.4;
/// The jaw's hinge: in front of the ears, a little below the eye line.
pub const JAW_PIVOT: [f64; 3] = [0.0, -1.2, 0.3];
/// The head's pivot on the neck (feature point 7.1), below and behind the head.
pub const HEAD_PIVOT: [f64; 3] = [0.0, -9.0, -2.0];

/// Positions, drawn vertices (a position and a texture pixel) and triangles.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Positions, model units.
    pub positions: Vec<[f64; 3]>,
    /// Drawn vertices: position index and texture pixel `(column, row)`, `(0, 0)` top-left.
    pub verts: Vec<(u32, [f64; 2])>,
    /// Triangles over drawn vertices, counter-clockwise seen from outside.
    pub tris: Vec<[u32; 3]>,
}

impl Mesh {
    fn position(&mut self, p: [f64; 3]) -> u32 {
        self.positions.push(p);
        (self.positions.len() - 1) as u32
    }

    fn vert(&mut self, position: u32, texel: [f64; 2]) -> u32 {
        self.verts.push((position, texel));
        (self.verts.len() - 1) as u32
    }

    fn at(&self, v: u32) -> [f64; 3] {
        self.positions[self.verts[v as usize].0 as usize]
    }

    /// A triangle wound so that its normal points along `hint`; dropped when two corners share a
    /// position (a strip collapsing into a corner).
    fn facing(&mut self, a: u32, b: u32, c: u32, hint: [f64; 3]) {
        let (pa, pb, pc) = (self.verts[a as usize].0, self.verts[b as usize].0, self.verts[c as usize].0);
        if pa == pb || pb == pc || pa == pc {
            return;
        }
        let (p, q, r) = (self.at(a), self.at(b), self.at(c));
        let n = cross(sub(q, p), sub(r, p));
        if dot(n, hint) >= 0.0 {
            self.tris.push([a, b, c]);
        } else {
            self.tris.push([a, c, b]);
        }
    }

    /// The quad `a b c d` as two triangles facing `hint`.
    fn quad(&mut self, [a, b, c, d]: [u32; 4], hint: [f64; 3]) {
        self.facing(a, b, c, hint);
        self.facing(a, c, d, hint);
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// The texture tiles of the parts, in pixels `(x, y, width, height)` of the strip under the head.
pub mod tiles {
    /// Eyeball: a polar map, the pupil at the centre, [`super::EYE_TILE_THETA`] at the edge.
    pub const EYE: [f64; 4] = [0.0, 448.0, 64.0, 64.0];
    /// Lid margins: one colour.
    pub const MARGIN: [f64; 4] = [64.0, 448.0, 16.0, 16.0];
    /// Inner lips: lip red at the top, dark at the bottom.
    pub const INNER_LIP: [f64; 4] = [64.0, 464.0, 16.0, 48.0];
    /// Mouth cavity: a polar map, dark red at the rim to black at the back.
    pub const CAVITY: [f64; 4] = [80.0, 448.0, 64.0, 64.0];
    /// Upper teeth (top half) and lower teeth (bottom half).
    pub const TEETH: [f64; 4] = [144.0, 448.0, 128.0, 64.0];
    /// Tongue.
    pub const TONGUE: [f64; 4] = [272.0, 448.0, 64.0, 64.0];
}

/// The polar angle (from the pupil) at the eye tile's edge; beyond it the tile's edge repeats.
pub const EYE_TILE_THETA: f64 = 60.0;
/// Polar angles of the eyeball's rings, degrees: the pupil's edge, the iris, the limbus, sclera.
pub const EYE_RINGS: [f64; 10] = [8.5, 14.0, 20.0, 26.0, 33.0, 42.0, 54.0, 68.0, 84.0, 100.0];
/// Segments round the eyeball.
const EYE_SEGMENTS: usize = 24;

/// A pixel inside a tile, from coordinates in 0..=1 across it, kept 1.5 pixels off its border so
/// that bilinear sampling never reads the neighbouring tile.
fn in_tile(tile: [f64; 4], u: f64, v: f64) -> [f64; 2] {
    let m = 1.5;
    [tile[0] + m + u.clamp(0.0, 1.0) * (tile[2] - 2.0 * m), tile[1] + m + v.clamp(0.0, 1.0) * (tile[3] - 2.0 * m)]
}

/// Which copy of a cut position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Copy {
    /// Not on a cut.
    Single,
    /// The copy above a cut (upper lid, upper lip).
    Upper,
    /// The copy below a cut.
    Lower,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    pos: u32,
    vert: u32,
    /// The lower copy on a cut: position and drawn vertex.
    low: Option<(u32, u32)>,
}

/// What the manifest needs from the mesh.
#[derive(Clone, Debug)]
pub struct Built {
    /// The mesh.
    pub mesh: Mesh,
    /// The eye opening.
    pub lens: Lens,
    /// Every position of the head's skin (the grid, lid margins and inner lips).
    pub skin: Vec<u32>,
    /// Upper and lower eyelids, left then right.
    pub upper_lid: [Vec<u32>; 2],
    /// Lower eyelids.
    pub lower_lid: [Vec<u32>; 2],
    /// The upper lip and the skin above it.
    pub upper_lip: Vec<u32>,
    /// The lower lip and the skin below it.
    pub lower_lip: Vec<u32>,
    /// The tongue.
    pub tongue: Vec<u32>,
    /// Eyeballs, left then right.
    pub eyes: [Vec<u32>; 2],
    /// Pupils (the pole and the pupil's edge ring).
    pub pupils: [Vec<u32>; 2],
    /// What open_jaw turns.
    pub jaw: Vec<u32>,
    /// Feature points.
    pub feature_points: Vec<(FeaturePoint, u32)>,
    /// Positions of the head grid (before the parts).
    pub grid_positions: usize,
}

/// The columns: `ψ` from −π to π (the last repeats the first, on the texture's other edge), with
/// the eye corners, the eyes' middles and the lip corners on columns, finer over the face.
fn columns(lens: &Lens) -> Vec<f64> {
    use std::f64::consts::{FRAC_PI_2, PI};
    let mut knots = vec![
        0.0,
        psi_at(X_MOUTH, Y_MOUTH),
        psi_at(X_EYE - lens.w, Y_EYE),
        psi_at(X_EYE, Y_EYE),
        psi_at(X_EYE + lens.w, Y_EYE),
        psi_at(4.6, Y_EYE),
        FRAC_PI_2,
        PSI_EAR - 0.16,
        PSI_EAR + 0.16,
        PI,
    ];
    knots.sort_by(f64::total_cmp);
    let a = crate::design::section(Y_EYE).a;
    let mut half = vec![0.0];
    for w in knots.windows(2) {
        let (p0, p1) = (w[0], w[1]);
        let (n, _) = if p1 <= psi_at(4.6, Y_EYE) + 1e-12 {
            (((sin(p1) - sin(p0)) * a / 0.22).ceil(), 0)
        } else if p1 <= FRAC_PI_2 + 1e-12 {
            (((p1 - p0) * a / 0.55).ceil(), 0)
        } else if p1 <= PSI_EAR + 0.16 + 1e-12 {
            (((p1 - p0) / 0.045).ceil(), 0)
        } else {
            (((p1 - p0) / 0.3).ceil(), 0)
        };
        let n = n.max(1.0) as usize;
        for k in 1..=n {
            half.push(if k == n { p1 } else { p0 + (p1 - p0) * k as f64 / n as f64 });
        }
    }
    let mut cols: Vec<f64> = half.iter().rev().map(|&p| -p).collect();
    cols.extend_from_slice(&half[1..]);
    cols
}

/// The rows: `t` from the neck to just under the crown's pole, with the nose base, the lip line and
/// the eye line on rows, finer around the eyes and the mouth.
fn rows() -> Vec<f64> {
    // (start, end, step)
    let spans: [(f64, f64, f64); 13] = [
        (T_BOTTOM, -13.5, 3.0),
        (-13.5, -11.6, 2.0),
        (-11.6, -10.6, 0.25),
        (-10.6, -9.6, 0.25),
        (-9.6, -7.8, 0.3),
        (-7.8, Y_MOUTH, 0.22),
        (Y_MOUTH, Y_NOSE_BASE, 0.22),
        (Y_NOSE_BASE, -2.2, 0.22),
        (-2.2, -1.0, 0.3),
        (-1.0, Y_EYE, 0.21),
        (Y_EYE, 2.8, 0.22),
        (2.8, T_CROWN, 0.3),
        (T_CROWN, T_TOP, 0.9),
    ];
    let mut out = vec![T_BOTTOM];
    for (a, b, step) in spans {
        let n = ((b - a) / step).ceil().max(1.0) as usize;
        for k in 1..=n {
            out.push(if k == n { b } else { a + (b - a) * k as f64 / n as f64 });
        }
    }
    out.pop(); // T_TOP is the pole, a single position.
    out
}

/// The vertical shift that opens the eyes, for column `ψ`, row `t` and copy.
fn eye_warp(lens: &Lens, psi: f64, t: f64, copy: Copy) -> f64 {
    if cos(psi) <= 0.0 {
        return 0.0;
    }
    let x = column_x(psi, Y_EYE);
    let mut shift = 0.0;
    for side in SIDES {
        let dx = x - side * X_EYE;
        if dx.abs() >= lens.w {
            continue;
        }
        let g = lens.g(dx);
        let (up, down) = (KAPPA * g, (1.0 - KAPPA) * g);
        shift += if t > Y_EYE {
            up * (1.0 - (t - Y_EYE) / EYE_WARP).max(0.0)
        } else if t < Y_EYE {
            -down * (1.0 - (Y_EYE - t) / EYE_WARP).max(0.0)
        } else {
            match copy {
                Copy::Upper => up,
                Copy::Lower => -down,
                Copy::Single => 0.0,
            }
        };
    }
    shift
}

/// Builds the whole face.
pub fn build() -> Built {
    let lens = Lens::solve();
    let cols = columns(&lens);
    let rows = rows();
    let nc = cols.len() - 1;
    let row_of = |t: f64| rows.iter().position(|&r| r == t).expect("a knot row");
    let col_of =
        |psi: f64| cols.iter().position(|&c| c == psi).unwrap_or_else(|| panic!("no column {psi} in {cols:?}"));
    let (je, jm) = (row_of(Y_EYE), row_of(Y_MOUTH));
    let mouth = psi_at(X_MOUTH, Y_MOUTH);
    let eye_cols = |side: f64| {
        let (a, b) = (psi_at(X_EYE - lens.w, Y_EYE), psi_at(X_EYE + lens.w, Y_EYE));
        if side > 0.0 { (col_of(a), col_of(b)) } else { (col_of(-b), col_of(-a)) }
    };
    let cut = |j: usize, i: usize| -> bool {
        if j == jm {
            return cols[i].abs() < mouth - 1e-12;
        }
        if j == je {
            return SIDES.iter().any(|&s| {
                let (a, b) = eye_cols(s);
                i > a && i < b
            });
        }
        false
    };

    let mut m = Mesh::default();
    let mut nodes: Vec<Vec<Node>> = Vec::with_capacity(rows.len());
    // Per position of the grid: its column, row and copy, for the lists below.
    let mut info: Vec<(usize, usize, Copy)> = Vec::new();
    for (j, &t) in rows.iter().enumerate() {
        let mut row = Vec::with_capacity(nc + 1);
        for (i, &psi) in cols.iter().enumerate() {
            let place = |m: &mut Mesh, info: &mut Vec<(usize, usize, Copy)>, copy: Copy, pos: Option<u32>| {
                let te = t + eye_warp(&lens, psi, t, copy);
                let pos = pos.unwrap_or_else(|| {
                    info.push((i, j, copy));
                    m.position(surface(psi, te))
                });
                // The lips' two copies read the texture a hair apart, each on its own lip.
                let tex_t = match (j == jm, copy) {
                    (true, Copy::Upper) => te + 0.05,
                    (true, Copy::Lower) => te - 0.05,
                    _ => te,
                };
                let vert = m.vert(pos, texel_of(psi, tex_t));
                (pos, vert)
            };
            let seam = (i == nc).then(|| row[0]).map(|n: Node| n.pos);
            if cut(j, i) {
                let (pos, vert) = place(&mut m, &mut info, Copy::Upper, None);
                let low = place(&mut m, &mut info, Copy::Lower, None);
                row.push(Node { pos, vert, low: Some(low) });
            } else {
                let (pos, vert) = place(&mut m, &mut info, Copy::Single, seam);
                row.push(Node { pos, vert, low: None });
            }
        }
        nodes.push(row);
    }
    // Cells: a cut row's upper copy under the cell above it, its lower copy over the cell below.
    for j in 0..rows.len() - 1 {
        for i in 0..nc {
            let bottom = |n: Node| n.vert;
            let top = |n: Node| n.low.map_or(n.vert, |l| l.1);
            let (a, b) = (bottom(nodes[j][i]), bottom(nodes[j][i + 1]));
            let (c, d) = (top(nodes[j + 1][i + 1]), top(nodes[j + 1][i]));
            // Mirror-symmetric diagonals, so the two halves of the face deform alike.
            if cols[i] + cols[i + 1] >= 0.0 {
                m.tris.push([a, b, c]);
                m.tris.push([a, c, d]);
            } else {
                m.tris.push([a, b, d]);
                m.tris.push([b, c, d]);
            }
        }
    }
    let top = rows.len() - 1;
    let pole = m.position(surface(0.0, T_TOP));
    info.push((0, rows.len(), Copy::Single));
    for i in 0..nc {
        let mid = 0.5 * (cols[i] + cols[i + 1]);
        let v = m.vert(pole, [texel_of(mid, T_TOP)[0], 0.5]);
        m.tris.push([nodes[top][i].vert, nodes[top][i + 1].vert, v]);
    }
    let grid_positions = m.positions.len();

    // Lists over the grid.
    let mut skin: Vec<u32> = (0..grid_positions as u32).collect();
    let mut upper_lid = [Vec::new(), Vec::new()];
    let mut lower_lid = [Vec::new(), Vec::new()];
    let mut upper_lip = Vec::new();
    let mut lower_lip = Vec::new();
    let mut jaw = Vec::new();
    for (p, &(i, j, copy)) in info.iter().enumerate() {
        let p32 = p as u32;
        let [x, y, z] = m.positions[p];
        let front = j < rows.len() && cos(cols[i]) > 0.2;
        let t = if j < rows.len() { rows[j] } else { T_TOP };
        if front {
            for (k, side) in SIDES.iter().enumerate() {
                let near = (x - side * X_EYE).abs() < 1.7;
                let on_eye_row = j == je;
                if near && y < 2.3 && (t > Y_EYE || (on_eye_row && copy != Copy::Lower)) {
                    upper_lid[k].push(p32);
                }
                if near && y > -1.3 && (t < Y_EYE || (on_eye_row && copy == Copy::Lower)) {
                    lower_lid[k].push(p32);
                }
            }
            let near = x.abs() < 3.4;
            let on_mouth_row = j == jm;
            if near && y < -3.2 && (t > Y_MOUTH || (on_mouth_row && copy != Copy::Lower)) {
                upper_lip.push(p32);
            }
            if near && y > -8.8 && (t < Y_MOUTH || (on_mouth_row && copy == Copy::Lower)) {
                lower_lip.push(p32);
            }
        }
        let is_jaw = if j >= rows.len() || t < -11.3 || z < -0.5 {
            false
        } else if j == jm && copy != Copy::Single {
            copy == Copy::Lower
        } else if x.abs() <= X_MOUTH {
            t < Y_MOUTH
        } else {
            y < Y_MOUTH - 1.25 * (x.abs() - X_MOUTH)
        };
        if is_jaw {
            jaw.push(p32);
        }
    }

    // Feature points on the grid.
    let mut fps: Vec<(FeaturePoint, u32)> = Vec::new();
    let fp = |g: u8, i: u8| FeaturePoint::new(g, i);
    let nearest = |m: &Mesh, x: f64, y: f64| -> u32 {
        let mut best = (f64::MAX, 0u32);
        for (p, &(i, j, copy)) in info.iter().enumerate() {
            if copy != Copy::Single || j >= rows.len() || cos(cols[i]) < 0.5 {
                continue;
            }
            let q = m.positions[p];
            let d = (q[0] - x) * (q[0] - x) + (q[1] - y) * (q[1] - y);
            if d < best.0 {
                best = (d, p as u32);
            }
        }
        best.1
    };
    for (k, side) in SIDES.iter().enumerate() {
        let k8 = k as u8;
        let c = col_of(side * psi_at(X_EYE, Y_EYE));
        let n = nodes[je][c];
        fps.push((fp(3, 1 + k8), n.pos));
        fps.push((fp(3, 3 + k8), n.low.expect("the eye's middle is cut").0));
        fps.push((fp(4, 1 + k8), nearest(&m, side * 1.1, 1.6)));
        fps.push((fp(4, 3 + k8), nearest(&m, side * X_EYE, 2.05)));
        fps.push((fp(4, 5 + k8), nearest(&m, side * 4.3, 1.75)));
        fps.push((fp(5, 1 + k8), nearest(&m, side * 3.9, -3.6)));
        fps.push((fp(5, 3 + k8), nearest(&m, side * 3.3, -1.5)));
        let corner = nodes[jm][col_of(side * mouth)].pos;
        fps.push((fp(8, 3 + k8), corner));
        fps.push((fp(2, 4 + k8), corner));
        let mid = cols.iter().enumerate().filter(|(_, p)| p.abs() < mouth).min_by(|a, b| {
            (column_x(*a.1, Y_MOUTH) - side * 1.1).abs().total_cmp(&(column_x(*b.1, Y_MOUTH) - side * 1.1).abs())
        });
        let mid = nodes[jm][mid.expect("columns inside the mouth").0];
        fps.push((fp(2, 6 + k8), mid.pos));
        fps.push((fp(2, 8 + k8), mid.low.expect("inside the mouth is cut").0));
        fps.push((fp(8, 5 + k8), nearest(&m, side * 1.1, -4.95)));
        fps.push((fp(8, 7 + k8), nearest(&m, side * 1.1, -6.25)));
        fps.push((fp(9, 1 + k8), nearest(&m, side * 0.95, -3.05)));
        // Ears: on the flap, by grid parameters.
        let ear_at = |psi: f64, t: f64| -> u32 {
            let i = (0..nc).min_by(|&a, &b| (cols[a] - psi).abs().total_cmp(&(cols[b] - psi).abs())).unwrap_or(0);
            let j = (0..rows.len()).min_by(|&a, &b| (rows[a] - t).abs().total_cmp(&(rows[b] - t).abs())).unwrap_or(0);
            nodes[j][i].pos
        };
        fps.push((fp(10, 1 + k8), ear_at(side * PSI_EAR, 1.3)));
        fps.push((fp(10, 3 + k8), ear_at(side * (PSI_EAR + 0.15), Y_EAR)));
    }
    let centre = nodes[jm][col_of(0.0)];
    fps.push((fp(2, 2), centre.pos));
    fps.push((fp(2, 3), centre.low.expect("the lips' middle is cut").0));
    fps.push((fp(2, 1), nearest(&m, 0.0, -9.5)));
    fps.push((fp(2, 10), nearest(&m, 0.0, -8.3)));
    fps.push((fp(8, 1), nearest(&m, 0.0, -4.88)));
    fps.push((fp(8, 2), nearest(&m, 0.0, -6.35)));
    fps.push((fp(9, 15), nodes[row_of(Y_NOSE_BASE)][col_of(0.0)].pos));
    let tip = (0..rows.len())
        .filter(|&j| (-3.0..=-2.0).contains(&rows[j]))
        .map(|j| nodes[j][col_of(0.0)].pos)
        .max_by(|&a, &b| m.positions[a as usize][2].total_cmp(&m.positions[b as usize][2]))
        .expect("rows over the nose tip");
    fps.push((fp(9, 3), tip));

    // Lid margins: from each lid edge back onto the eyeball, so the lids have a thickness.
    for (k, side) in SIDES.iter().enumerate() {
        let (a, b) = eye_cols(*side);
        let e = eyeball_centre(*side);
        for upper in [true, false] {
            let mut edge = Vec::new();
            let mut back = Vec::new();
            for (i, &n) in nodes[je].iter().enumerate().take(b + 1).skip(a) {
                let pos = if i == a || i == b || upper { n.pos } else { n.low.expect("cut").0 };
                let p = m.positions[pos as usize];
                let u = (i - a) as f64 / (b - a) as f64;
                let texel = crate::mesh::in_tile(tiles::MARGIN, u, 0.2);
                edge.push(m.vert(pos, texel));
                let bpos = if i == a || i == b {
                    pos
                } else {
                    let (dx, dy) = (p[0] - e[0], p[1] - e[1]);
                    let z = e[2] + (EYE_R * EYE_R - dx * dx - dy * dy).max(0.0).sqrt() - 0.03;
                    let q = m.position([p[0], p[1], z]);
                    skin.push(q);
                    if upper {
                        upper_lid[k].push(q)
                    } else {
                        lower_lid[k].push(q)
                    }
                    q
                };
                back.push(m.vert(bpos, crate::mesh::in_tile(tiles::MARGIN, u, 0.8)));
            }
            let hint = if upper { [0.0, -1.0, 0.3] } else { [0.0, 1.0, 0.3] };
            for w in 0..edge.len() - 1 {
                m.quad([edge[w], edge[w + 1], back[w + 1], back[w]], hint);
            }
        }
    }

    // Inner lips: each lip's edge curls back into the mouth.
    let (ma, mb) = (col_of(-mouth), col_of(mouth));
    for upper in [true, false] {
        let mut strips: [Vec<u32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for (i, &n) in nodes[jm].iter().enumerate().take(mb + 1).skip(ma) {
            let corner = i == ma || i == mb;
            let pos = if corner || upper { n.pos } else { n.low.expect("cut").0 };
            let p = m.positions[pos as usize];
            let u = (i - ma) as f64 / (mb - ma) as f64;
            strips[0].push(m.vert(pos, in_tile(tiles::INNER_LIP, u, 0.0)));
            let env = 1.0 - (p[0] / X_MOUTH) * (p[0] / X_MOUTH);
            for (r, (dy, dz)) in [(0.16, 0.22), (0.28, 0.42)].into_iter().enumerate() {
                let q = if corner {
                    pos
                } else {
                    let s = if upper { 1.0 } else { -1.0 };
                    let q = m.position([p[0], p[1] + s * dy * env, p[2] - dz * env]);
                    skin.push(q);
                    if upper {
                        upper_lip.push(q);
                    } else {
                        lower_lip.push(q);
                        jaw.push(q);
                    }
                    q
                };
                strips[r + 1].push(m.vert(q, in_tile(tiles::INNER_LIP, u, 0.45 + 0.55 * r as f64)));
            }
        }
        let hint = if upper { [0.0, -1.0, 0.2] } else { [0.0, 1.0, 0.2] };
        for r in 0..2 {
            for w in 0..strips[0].len() - 1 {
                m.quad([strips[r][w], strips[r][w + 1], strips[r + 1][w + 1], strips[r + 1][w]], hint);
            }
        }
    }

    // The parts behind the cuts.
    let z_lips = |x: f64| surface(psi_at(x, Y_MOUTH), Y_MOUTH)[2];
    let mut eyes = [Vec::new(), Vec::new()];
    let mut pupils = [Vec::new(), Vec::new()];
    for (k, side) in SIDES.iter().enumerate() {
        let e = eyeball_centre(*side);
        let first = m.positions.len() as u32;
        let pole = m.position([e[0], e[1], e[2] + EYE_R]);
        let pole_v = m.vert(pole, eye_texel(0.0, 0.0));
        let mut ring_v: Vec<Vec<u32>> = Vec::new();
        for (r, &theta) in EYE_RINGS.iter().enumerate() {
            let th = theta.to_radians();
            let mut ring = Vec::new();
            for s in 0..EYE_SEGMENTS {
                let al = s as f64 / EYE_SEGMENTS as f64 * std::f64::consts::TAU;
                let (st, ct, sa, ca) = (sin(th), cos(th), sin(al), cos(al));
                let p = m.position([e[0] + EYE_R * st * ca, e[1] + EYE_R * st * sa, e[2] + EYE_R * ct]);
                if r == 0 {
                    pupils[k].push(p);
                }
                ring.push(m.vert(p, eye_texel(theta, al)));
            }
            ring_v.push(ring);
        }
        pupils[k].insert(0, pole);
        let out = |m: &Mesh, v: u32| sub(m.at(v), e);
        for s in 0..EYE_SEGMENTS {
            let s1 = (s + 1) % EYE_SEGMENTS;
            let (a, b) = (ring_v[0][s], ring_v[0][s1]);
            let hint = out(&m, a);
            m.facing(pole_v, a, b, hint);
            for r in 0..EYE_RINGS.len() - 1 {
                let q = [ring_v[r][s], ring_v[r][s1], ring_v[r + 1][s1], ring_v[r + 1][s]];
                let hint = out(&m, q[0]);
                m.quad(q, hint);
            }
        }
        eyes[k] = (first..m.positions.len() as u32).collect();
    }

    // Teeth: two bands along the dental arch, behind the inner lips.
    let mut lower_teeth = Vec::new();
    for upper in [true, false] {
        const COLS: usize = 13;
        let heights: [f64; 3] = if upper { [-0.3, 0.3, 0.85] } else { [-0.85, -0.5, -0.2] };
        let mut grid: Vec<Vec<u32>> = Vec::new();
        for (r, h) in heights.iter().enumerate() {
            let mut row = Vec::new();
            for c in 0..COLS {
                let u = c as f64 / (COLS - 1) as f64;
                let x = -2.0 + 4.0 * u;
                let back = if upper { 0.55 + 0.08 * r as f64 } else { 0.68 + 0.06 * (2 - r) as f64 };
                let p = m.position([x, Y_MOUTH + h, z_lips(x) - back]);
                if !upper {
                    lower_teeth.push(p);
                }
                let v = if upper { 0.5 * (1.0 - r as f64 / 2.0) } else { 0.5 + 0.5 * (1.0 - r as f64 / 2.0) };
                row.push(m.vert(p, in_tile(tiles::TEETH, u, v)));
            }
            grid.push(row);
        }
        for r in 0..2 {
            for c in 0..COLS - 1 {
                m.quad([grid[r][c], grid[r][c + 1], grid[r + 1][c + 1], grid[r + 1][c]], [0.0, 0.0, 1.0]);
            }
        }
    }
    jaw.extend_from_slice(&lower_teeth);

    // The tongue: a low dome on the floor of the mouth, its tip behind the lower teeth.
    let mut tongue = Vec::new();
    let (tc, tr) = (9usize, 6usize);
    let mut tg: Vec<Vec<u32>> = Vec::new();
    let z0 = z_lips(0.0);
    let tongue_at = |s: f64, r: f64| -> [f64; 3] {
        let width = 0.95 + 0.45 * r;
        [width * s, Y_MOUTH - 0.55 + 0.3 * (1.0 - s * s) * (0.6 + 0.4 * r), z0 - 0.95 - 1.6 * r]
    };
    for r in 0..tr {
        let mut row = Vec::new();
        for c in 0..tc {
            let s = -1.0 + 2.0 * c as f64 / (tc - 1) as f64;
            let rr = r as f64 / (tr - 1) as f64;
            let p = tongue_at(s, rr);
            let pos = m.position(p);
            tongue.push(pos);
            row.push(m.vert(pos, in_tile(tiles::TONGUE, 0.5 + 0.5 * s, rr)));
        }
        tg.push(row);
    }
    for r in 0..tr - 1 {
        for c in 0..tc - 1 {
            m.quad([tg[r][c], tg[r][c + 1], tg[r + 1][c + 1], tg[r + 1][c]], [0.0, 1.0, 0.3]);
        }
    }
    let tongue_point = |m: &Mesh, s: f64, r: f64| -> u32 {
        let c = ((s + 1.0) * 0.5 * (tc - 1) as f64).round() as usize;
        let rr = (r * (tr - 1) as f64).round() as usize;
        m.verts[tg[rr][c] as usize].0
    };
    fps.push((fp(6, 1), tongue_point(&m, 0.0, 0.0)));
    fps.push((fp(6, 2), tongue_point(&m, 0.0, 0.6)));
    fps.push((fp(6, 3), tongue_point(&m, 1.0, 0.4)));
    fps.push((fp(6, 4), tongue_point(&m, -1.0, 0.4)));
    jaw.extend_from_slice(&tongue);

    // The mouth cavity: a cup whose rim follows the skin just behind it, around the lips.
    const SEG: usize = 20;
    const RINGS: usize = 4;
    let cy = Y_MOUTH - 0.1;
    let z_back = z0 - 3.2;
    let mut cup: Vec<Vec<u32>> = Vec::new();
    for r in 0..RINGS {
        let tau = r as f64 / RINGS as f64;
        let (ct, st) = (cos(tau * std::f64::consts::FRAC_PI_2), sin(tau * std::f64::consts::FRAC_PI_2));
        let mut ring = Vec::new();
        for s in 0..SEG {
            let ph = s as f64 / SEG as f64 * std::f64::consts::TAU;
            let (rx, ry) = (3.05 * cos(ph), 1.8 * sin(ph));
            let rim_z = surface(psi_at(rx, cy + ry), cy + ry)[2] - 0.3;
            let p = [rx * ct, cy + ry * ct, rim_z * (1.0 - st) + z_back * st];
            let pos = m.position(p);
            if p[1] < Y_MOUTH - 0.2 {
                jaw.push(pos);
            }
            ring.push(m.vert(pos, cavity_texel(tau, ph)));
        }
        cup.push(ring);
    }
    let back = m.position([0.0, cy, z_back]);
    let back_v = m.vert(back, cavity_texel(1.0, 0.0));
    for s in 0..SEG {
        let s1 = (s + 1) % SEG;
        for r in 0..RINGS - 1 {
            m.quad([cup[r][s], cup[r][s1], cup[r + 1][s1], cup[r + 1][s]], cup_hint(&m, cup[r][s]));
        }
        m.facing(cup[RINGS - 1][s], cup[RINGS - 1][s1], back_v, [0.0, 0.0, 1.0]);
    }

    // 7.1: the head's pivot, a position of its own (no triangle uses it).
    let neck = m.position(HEAD_PIVOT);
    fps.push((fp(7, 1), neck));
    for (k, side) in SIDES.iter().enumerate() {
        let pole = eyes[k][0];
        debug_assert_eq!(m.positions[pole as usize][0], side * X_EYE);
        fps.push((fp(3, 5 + k as u8), pole));
    }

    fps.sort();
    for list in [&mut skin, &mut upper_lip, &mut lower_lip, &mut jaw, &mut tongue] {
        list.sort_unstable();
        list.dedup();
    }
    for list in upper_lid.iter_mut().chain(lower_lid.iter_mut()) {
        list.sort_unstable();
        list.dedup();
    }
    Built {
        mesh: m,
        lens,
        skin,
        upper_lid,
        lower_lid,
        upper_lip,
        lower_lip,
        tongue,
        eyes,
        pupils,
        jaw,
        feature_points: fps,
        grid_positions,
    }
}

/// Inside the cup: toward its axis and forward.
fn cup_hint(m: &Mesh, v: u32) -> [f64; 3] {
    let p = m.at(v);
    [-0.5 * p[0], -0.5 * (p[1] - Y_MOUTH), 1.0]
}

/// The eye tile's pixel for polar angle `theta` (degrees from the pupil) and azimuth `al`.
fn eye_texel(theta: f64, al: f64) -> [f64; 2] {
    let r = (theta / EYE_TILE_THETA).min(1.0) * 0.5;
    in_tile(tiles::EYE, 0.5 + r * cos(al), 0.5 - r * sin(al))
}

/// The cavity tile's pixel at depth `tau` (0 rim, 1 back) and angle `ph`.
fn cavity_texel(tau: f64, ph: f64) -> [f64; 2] {
    let r = 0.5 * (1.0 - tau);
    in_tile(tiles::CAVITY, 0.5 + r * cos(ph), 0.5 - r * sin(ph))
}

/// The squared distance between two positions (for tests and the README's numbers).
pub fn distance2(a: [f64; 3], b: [f64; 3]) -> f64 {
    dist2(a, b)
}
