//! The folder's README: what the face is, how it was made, and its numbers, written by the same
//! run that writes the files so that it never goes stale.

use std::fmt::Write;

use fap_codec::{FAP_TABLE, Fapu, FeaturePoint};
use peri_engine::face::manifest::Manifest;
use peri_engine::model::Mesh;

use crate::design;
use crate::mesh::Built;
use crate::peris;

/// What the README reports.
pub struct Facts<'a> {
    pub manifest: &'a Manifest,
    pub built: &'a Built,
    pub parsed: &'a Mesh,
    pub peris: &'a [peris::Built],
    pub close_eyelid: i32,
}

pub fn text(f: &Facts<'_>) -> String {
    let mut s = String::new();
    let m = f.manifest;
    let point = |name: &str| -> [f64; 3] {
        let p = f.parsed.positions[m.feature_points[name] as usize];
        [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
    };
    let fapu = Fapu::from_feature_points(|p: FeaturePoint| Some(point(&p.to_string()))).expect("FAPU points");
    let k = 1024.0;
    let _ = writeln!(s, "# `synthetic`: a generated head for facecast\n");
    let _ = writeln!(
        s,
        "A synthetic adult head, made entirely by a program: `tools/synthetic-face` writes every file \
         of this folder, the same bytes on every run and every machine (no clock, no platform maths, \
         no randomness but a fixed hash). It was the default face until the scanned head \
         (`assets/faces/james`) replaced it; it stays as a second test face with eyeballs. Do not edit the \
         files by hand: change the program and run\n\n\
         ```sh\ncargo run -p synthetic-face --release -- assets/faces/synthetic\n```\n\n\
         `cargo test -p synthetic-face` regenerates the folder and fails if any file differs from the \
         committed one, and loads it with `Face::load_dir`.\n"
    );
    let _ = writeln!(s, "## Files\n");
    let _ = writeln!(s, "| file | what |\n|---|---|");
    let _ = writeln!(s, "| `face.json` | the manifest (`docs/model-format.md`): feature points, regions, rig, PERIs |");
    let _ = writeln!(
        s,
        "| `mesh.obj` | {} positions, {} texture coordinates, {} triangles, counter-clockwise seen from outside |",
        f.parsed.positions.len(),
        f.built.mesh.verts.len(),
        f.parsed.triangles.len()
    );
    let _ = writeln!(s, "| `texture.png` | 512 × 512, 8-bit sRGB, painted procedurally |");
    for p in f.peris {
        for (path, _) in &p.files {
            let _ = writeln!(s, "| `{path}` | ratio image of PERI `{}` (16-bit log ratios) |", p.entry.name);
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "## How it is made\n");
    let _ = writeln!(
        s,
        "Units are centimetres; +x is the face's own left, +y up, +z toward the viewer. The head is one \
         surface of two parameters, ψ round the head (0 at the front) and t, the height up to y = {} and \
         then the elevation over the crown: horizontal cross-sections (flattened ellipses, U-shaped at the \
         chin, a neck below) with the features' relief added on the front (brow ridge, eye sockets, nose, \
         cheekbones, the muzzle, lips, the fold under the lower lip, the chin) and two ear flaps. The mesh \
         is a grid of {} positions over (ψ, t), finer over the eyes and the mouth, with a fan over the \
         crown's pole; the texture coordinate of every vertex is a fixed function of (ψ, t), so the painter \
         knows which point of the head every texel covers and paints brows, lips, lash lines, nostrils and \
         the hairline where the geometry has them.\n",
        design::T_CROWN,
        f.built.grid_positions
    );
    let _ = writeln!(
        s,
        "**The mouth is a cut**: along the lip line, between the lip corners 8.3 and 8.4, every position \
         is duplicated; the cells above use one copy (the upper lip's edge), the cells below the other. In \
         the neutral face the copies coincide (lips in contact). Each lip's edge curls back into the mouth \
         (two rows of inner lip), and behind them lie the upper and lower teeth, a tongue ({} positions, \
         `rig.tongue`) and the mouth cavity, a cup whose rim follows the skin just behind it; the cavity's \
         lower half, the lower teeth and the tongue turn with the jaw.\n",
        f.built.tongue.len()
    );
    let _ = writeln!(
        s,
        "**The eyes** are the same kind of cut along the eye line, pulled open: the upper lid edge carries \
         3.1 / 3.2, the lower 3.3 / 3.4, and the rows above and below make room over {} cm. Behind each \
         opening is an eyeball (a sphere of radius {} cm, {} positions, `rig.eye_l` / `rig.eye_r` about its \
         centre) with sclera, iris and pupil in the texture's eye tile; its front pole is 3.5 / 3.6 and the \
         pole with the first ring is `rig.pupil_l` / `rig.pupil_r`. A margin strip joins each lid edge to \
         the eyeball, so the lids have a thickness. FAP23–26 turn each eyeball about its centre and the \
         lids stay; FAP29/30 scale the pupil. `tests/render.rs` and, in the browser, \
         `tests/browser_studio.rs` check that a gaze frame moves the iris the way the eyes turn. The \
         eyeballs are part of the head's design (the lids are shaped over the same spheres), where the \
         scanned and the MediaPipe faces, which have none, get theirs from `tools/eyeballs`.\n",
        1.4,
        design::EYE_R,
        f.built.eyes[0].len()
    );
    let _ = writeln!(
        s,
        "*Why the eyes are round-ish.* `close_t_l_eyelid` (FAP19) moves 3.1 along (0, −1, 0.5) and every \
         other upper-lid position by the engine's raised cosine of its distance to 3.1, with a radius of \
         one IRISD0 (`deform::radius`). A lid position at the eye's corner is more than IRISD0 from 3.1 and \
         cannot move, so an opening as wide as a real eye's (about 2.6 × IRISD0) could never close. The \
         opening here is computed from that rule: at every column its height is what the lid travels there \
         when the middle has gone {} × IRISD0 down, so **FAP19 = FAP20 = {} closes both eyes fully** (the \
         lid's middle passes the lower lid a little); the result is {:.2} cm wide for an opening of {:.2} \
         cm. The value 1024 that Xface's files use for a blink closes the middle to {:.0} %. A larger \
         eyelid radius in the engine would allow a wider, more natural eye.\n",
        design::CLOSE_OVER,
        f.close_eyelid,
        2.0 * f.built.lens.w,
        fapu.irisd * k,
        100.0 * (1024.0 * 2.0 / 5f64.sqrt() / 1024.0).min(1.0)
    );
    let _ = writeln!(s, "## FAPU\n");
    let _ = writeln!(s, "| FAPU | from | cm |\n|---|---|---|");
    for (name, from, v) in [
        ("IRISD0", "3.1.y − 3.3.y", fapu.irisd),
        ("ES0", "3.5.x − 3.6.x", fapu.es),
        ("ENS0", "3.5.y − 9.15.y", fapu.ens),
        ("MNS0", "9.15.y − 2.2.y", fapu.mns),
        ("MW0", "8.3.x − 8.4.x", fapu.mw),
    ] {
        let _ = writeln!(s, "| {name} | {from} | {:.3} |", v * k);
    }
    let _ = writeln!(s, "\nES0 / MW0 = {:.2}.\n", fapu.es / fapu.mw);
    let _ = writeln!(s, "## Feature points\n");
    let _ = writeln!(
        s,
        "Every feature point a FAP from 3 to 68 moves is on a position of the mesh, so the face animates \
         every FAP (`animates` is absent). 7.1, the head's pivot, is a position of its own that no triangle \
         uses. 2.4 / 2.5 share the lip corners with 8.3 / 8.4 (in a closed mouth the inner and outer lip \
         contours meet there).\n"
    );
    let _ = writeln!(s, "| point | x | y | z |\n|---|---|---|---|");
    let mut names: Vec<(FeaturePoint, &String)> =
        m.feature_points.keys().map(|n| (FeaturePoint::parse(n).expect("a feature point"), n)).collect();
    names.sort();
    for (_, n) in names {
        let p = point(n);
        let _ = writeln!(s, "| {n} | {:.3} | {:.3} | {:.3} |", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "\n## Regions\n");
    let _ = writeln!(
        s,
        "A FAP in a region moves only the region's positions (`docs/model-format.md` §2). The lids' and \
         lips' regions keep the upper and lower lid and lip apart although their feature points are close; \
         `skin` keeps every other translational FAP off the eyeballs, teeth, tongue and cavity (a brow FAP's \
         radius reaches the eyeball). The lip corners' FAPs (6, 7, 12, 13, 53, 54, 59, 60) are in `skin`, \
         so a smile lifts both lips and the cheek beside them.\n"
    );
    let _ = writeln!(s, "| region | FAPs | positions |\n|---|---|---|");
    for r in &m.regions {
        let faps: Vec<String> = r.faps.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(s, "| {} | {} | {} |", r.name, faps.join(", "), r.vertices.len());
    }
    let _ = writeln!(s, "\n## Rig\n");
    let rig = &m.rig;
    let pivot = |p: [f32; 3]| format!("({}, {}, {})", p[0], p[1], p[2]);
    if let Some(j) = &rig.jaw {
        let _ = writeln!(
            s,
            "- `jaw`: pivot {}, the hinge in front of the ears; {} positions: the chin and lower face below \
             a line from each lip corner down and out to the jaw, the lower lip's copy of the cut and its \
             inner lip, the lower teeth, the tongue and the cavity's lower half. The boundary is a crease \
             when the jaw opens (the format has no per-position weights).",
            pivot(j.pivot),
            j.vertices.len()
        );
    }
    if let Some(h) = &rig.head {
        let _ = writeln!(
            s,
            "- `head`: pivot {} (7.1), on the neck below and behind the head; every position.",
            pivot(h.pivot)
        );
    }
    for (name, e) in [("eye_l", &rig.eye_l), ("eye_r", &rig.eye_r)] {
        if let Some(e) = e {
            let _ = writeln!(s, "- `{name}`: the eyeball's centre {}, {} positions.", pivot(e.pivot), e.vertices.len());
        }
    }
    let _ =
        writeln!(s, "- `pupil_l`, `pupil_r`: {} positions each; `tongue`: {}.\n", rig.pupil_l.len(), rig.tongue.len());
    let _ = writeln!(s, "## PERIs\n");
    let _ = writeln!(
        s,
        "Each PERI was made by painting the skin's change (dark furrows with a faint highlight beside \
         them) into a copy of the texture over its rectangle and handing neutral and expressive texture to \
         the engine's builder (`peri_engine::peri::builder::build_ratio`: keep the parts geometry moves, \
         copy a {}-pixel ring, smooth the seams, divide luminance). `source` is `synthetic`. Anchors are \
         the listed feature points where this texture has them, so the PERIs place themselves on other \
         faces. F is the mean of the signed driving FAP values; the full ratio shows at F = Fmax.\n",
        3
    );
    let _ =
        writeln!(s, "| PERI | rect [x, y, w, h] | driving | Fmax | ratio range | anchors |\n|---|---|---|---|---|---|");
    for p in f.peris {
        let e = &p.entry;
        let driving: Vec<String> = e
            .driving
            .iter()
            .map(|d| {
                let sign = if d.sign > 0.0 { "+" } else { "−" };
                format!("{sign}{} ({})", d.fap, FAP_TABLE[usize::from(d.fap) - 1].name)
            })
            .collect();
        let anchors: Vec<&str> = e.anchors.keys().map(String::as_str).collect();
        let _ = writeln!(
            s,
            "| `{}`{} | {:?} | {} | {} | {:.2}–{:.2} | {} |",
            e.name,
            if e.side.is_some() { " (+ side)" } else { "" },
            e.rect,
            driving.join(", "),
            e.fmax,
            p.darkest,
            p.lightest,
            anchors.join(", ")
        );
    }
    let _ = writeln!(s);
    for p in f.peris {
        let _ = writeln!(s, "- **{}**: {}", p.entry.name, p.why.split_whitespace().collect::<Vec<_>>().join(" "));
    }
    let _ = writeln!(
        s,
        "\nThe dimples' side views (`*_side.png`) have the crease narrower and a little further out on the \
         cheek, as a turned head foreshortens it; the engine blends them in by head yaw (equation 5)."
    );
    s
}
