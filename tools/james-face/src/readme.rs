//! The folder's README: what the face is, where it comes from, and every rule that made it.

use peri_engine::face::manifest::Manifest;
use peri_engine::model::Mesh;

use crate::eyes::{EYE_ROWS, EYEBALL_RADIUS, IRIS_PER_RADIUS, PUSH_BEHIND, SEGMENTS, SKIN_MARGIN, TYPICAL_EYE_WIDTH};
use crate::{
    Built, COLLAR_ABOVE_CHIN, IRIS_BRIGHTNESS, JAW_SIDE_SLOPE, LOWER_GUM, NOT_ANIMATED, REGION_FAPS, SKIN_FAPS,
    TEETH_BEHIND_SKIN, TRIM_BELOW_CHIN, UPPER_GUM,
};

fn f(x: f32) -> String {
    format!("{x:.3}")
}

pub(crate) fn text(b: &Built, m: &Manifest, parsed: &Mesh, peris: &[photo_peris::Built]) -> String {
    let p = |name: &str| parsed.positions[m.feature_points[name] as usize];
    let irisd = p("3.1").y - p("3.3").y;
    let es = p("3.5").x - p("3.6").x;
    let ens = p("3.5").y - p("9.15").y;
    let mns = p("9.15").y - p("2.2").y;
    let mw = p("8.3").x - p("8.4").x;
    let mut s = String::new();
    s += "# `james`: a scanned head for facecast\n\n";
    s += "The \"james\" head scan that ships in the `menpo3d` 0.8.6 source package (PyPI, BSD-3-Clause; its \
          licence is copied here as `LICENSE.txt`), converted into a facecast face folder \
          (`docs/model-format.md`) by `tools/james-face`. Do not edit these files by hand: fetch the inputs \
          and re-run the converter, which writes the same bytes every time:\n\n";
    s += "```sh\ntools/assets/fetch.sh                # PyPI menpo3d==0.8.6 (SHA-256 checked) -> target/assets-cache/james/\n\
          cargo run -p james-face --release -- target/assets-cache assets/faces/james\n```\n\n";
    s += "`cargo test -p james-face` regenerates the folder and compares it byte for byte when the cache is \
          present (and says it skipped that check when it is not), and loads the committed folder with \
          `Face::load_dir`.\n\n";
    s += "## Files\n\n| file | what |\n|---|---|\n";
    s += &format!(
        "| `mesh.obj` | {} positions, {} texture coordinates, {} triangles (the scan: {} positions, {} triangles) |\n",
        parsed.positions.len(),
        b.work.uv.len(),
        parsed.triangles.len(),
        b.scan_positions,
        b.scan_triangles
    );
    s += &format!(
        "| `texture.jpg` | {} × {}: the scan's photo texture cropped to what the mesh uses, resized, then a {}-row painted strip for the mouth cavity, a {}-row one for the upper teeth, a {}-row one for the lower teeth and a {}-row pink one for the tongue below it |\n",
        b.texture_size.0,
        b.texture_size.1,
        crate::STRIP_ROWS,
        crate::TEETH_ROWS,
        crate::LOWER_TEETH_ROWS,
        crate::TONGUE_ROWS
    );
    s += "| `face.json` | the manifest: feature points, regions, rig, `animates` |\n";
    s += "| `LICENSE.txt` | menpo3d's BSD-3-Clause licence, which covers the scan |\n\n";
    s += "## How it is made\n\n";
    s += "**Landmarks.** `james.ljson` holds the 68 iBUG points in 3D, grouped as chin 0–16, eye 17–22, eye 23–28, \
          brow 29–33, nose 34–42, brow 43–47, mouth 48–67; the converter reorders them to the usual iBUG numbering \
          (jaw 0–16, brows 17–26, nose 27–35, eyes 36–47, outer lip 48–59, inner lip 60–67). Below, landmark numbers \
          are iBUG's; the face's right side carries the low numbers (36 is the right eye's outer corner).\n\n";
    s += "**Axes and units.** The scan is in millimetres, roughly +y up and +z forward, turned a little. The x axis \
          is the mean of the unit vectors from 27 landmark pairs' right point to their left point (jaw, brows, eyes, \
          nostrils, lips): the scan's face is turned about 5.5° (yaw) and rolled 1.4°, and this turns it front-on. y is the \
          scan's own +y made perpendicular to x (the scan is upright; making the mouth-to-eyes line vertical \
          instead tipped the head 5° forward and made him look down more); z = x × y. The origin is the centre of the twelve eye landmarks; positions are scaled by 0.1 to \
          centimetres.\n\n";
    s += &format!(
        "**Trimming.** Triangles with a corner more than {TRIM_BELOW_CHIN} cm below the chin (landmark 8) are \
         dropped (the lower neck), and so are triangles centred less than {COLLAR_ABOVE_CHIN} cm above the chin \
         whose photo colour at the centroid is the shirt's, not skin (blue at least red − 10 with a mean over 60, \
         or brightest channel over 120 with all three within 25 % of it); then only the largest connected piece \
         is kept, and unused positions and texture coordinates go with the rest.\n\n"
    );
    s += "**Refinement.** The scan's edges are about 4 mm long. Triangles whose centroid lies within an ellipse \
          around each eye (semi-axes 2.4 × 1.5 cm, in front of the eye) or the mouth (3.6 × 1.6 cm) are split in four \
          at their edge midpoints, neighbours in two or three so no edge is left half split; the eyes get a second \
          pass (2.4 × 1.1 cm). New positions and texture coordinates are the midpoints, so the shape does not change; \
          the lids and lips just get rows to move.\n\n";
    let cheek = format!("{:.0} %", peri_engine::deform::CHEEK_SHARE * 100.0);
    s += &format!(
        "**The mouth cut.** The lips of the scan are closed and one surface. The cut runs along mesh edges (shortest \
         paths) from the outer lip corner 48 through the positions nearest the midpoints of the inner-lip pairs \
         61/67, 62/66, 63/65 to the corner 54: {} positions. Every one but the two corners is duplicated; triangles \
         whose centroid lies below the cut's polyline take the lower copy. Behind the cut lies a cavity: for every \
         interior cut position, upper teeth hanging behind the upper lip from {UPPER_GUM} cm above the cut \
         (their gum line: a real upper incisor's crown is about 1 cm tall, so a lip that a broad smile raises \
         uncovers tooth, not a dark gap) to 0.2 cm below it (hidden by the lower lip while the mouth is closed); \
         lower teeth from just under the cut to {LOWER_GUM} cm down, just behind the upper teeth's edge; both \
         on a dental arch (0.3 cm behind the cut in the middle, 0.75 cm at the corners) and at least \
         {TEETH_BEHIND_SKIN} cm behind the skin in front of them, their height tapering only near the corners. \
         Each lip's edge is joined to its teeth's gum by a strip (the lip's inside), so the teeth keep their \
         height when lip FAPs pull the lips away; then an upper, a back and a lower row, up to 1.8 cm deep in \
         the middle, closed at the corners by fans, and two-sided (every triangle also with the opposite \
         winding: the renderer culls back faces, and lip FAPs fold the strips over). The upper teeth, upper \
         and back rows stay with the head; the lower teeth and the lower row turn with the jaw. The lip \
         corners' FAPs (6, 7, 12, 13, 53, 54, 59, 60) are confined to region `corners` (the skin, the lips \
         and the cavity's rows), so a smile never drags the teeth. The region holds the whole skin because a \
         raised corner lifts the cheek too: the engine carries FAP12/59 (13/60) up along the line from the \
         corner to the cheek point 5.3 (5.4) under the eye, which rises by {cheek} of the corner's rise (`deform` \
         module doc). The cut makes the inner and outer corners one vertex (2.4 = 8.3, 2.5 = 8.4), and the \
         contour points of each lip lie closer than their falloffs reach: the engine shares such positions \
         between the active lip FAPs (their falloff-weighted mean, not their sum), so a stream that sends both \
         contours, as trackers and Xface do, moves the corners as far as it says and the lips keep their \
         thickness.\n\n\
         **Painted mouth (synthetic part).** The inside of the mouth is painted by the program, not \
         photographed: the cavity strip runs from the lips' moist inside (pink-red) through the fold behind \
         the teeth to the throat (near black), darker toward the corners, where the cheeks shade the mouth; \
         the teeth strips hold individual teeth at real widths along the cut (from the middle: central and \
         lateral incisor, canine, two premolars, a molar; upper {:?} cm, lower {:?} cm as seen from the front), \
         each a rounded crown lit down its middle, with a scalloped pink gum line that dips between teeth, a \
         thin shadow between neighbours, an edge rounded at the crown's corners and a little translucent, \
         the back teeth darker (the lower row darker still, in the upper's shadow).\n\n",
        b.mouth.path.len(),
        crate::UPPER_TEETH,
        crate::LOWER_TEETH
    );
    s += &format!(
        "**Tongue.** A grid of {} × {} positions (`rig.tongue`, region `tongue` for FAP43–46, all in the jaw), \
         0.6 × the mouth's width across and 1.3 cm long; its tip lies 0.45 cm behind the cut and 0.25 cm under \
         it, and it rises 0.35 cm to its back so that an open mouth shows its top; its borders curve down and \
         back; two-sided, coloured by the pink strip. With the lips closed it is hidden behind them.\n\n",
        crate::TONGUE_GRID.0 + 1,
        crate::TONGUE_GRID.1 + 1
    );
    let [el, er] = &b.eyes.eyes;
    s += &format!(
        "**Eyes.** The scan's eyes are painted on its surface (no eyeballs). For each eye, the lids are the polylines \
         through its six landmarks (corner, two upper, corner, two lower). The upper lid region holds the \
         positions between the corners, in front of the eye, from just above the lower lid line up to 6 mm above \
         the upper lid line; closing the lid (FAP19/20) moves 3.1/3.2 down and the region's positions with \
         them, by the engine's lid falloff between the eye's corners. The lower lid region is the band 4 mm under the lower lid line.\n\n\
         **Eyeballs.** Behind each opening the converter adds an eyeball (`rig.eye_l`/`eye_r`, turned by FAP23–26 \
         about its centre): a sphere cap of {} positions ({SEGMENTS} segments round, from the pupil to 120° \
         from it), its radius {EYEBALL_RADIUS} cm × the opening's width / {TYPICAL_EYE_WIDTH} cm (a typical \
         human eyeball for a typical eye): {} cm left, {} cm right. Its centre lies behind the centre of the \
         eye's six landmarks, as far forward as lets the pupil stay behind the scan's eye surface and every skin \
         position within its outline stay {SKIN_MARGIN} cm in front of it (what a closing lid slides over): \
         ({:.3}, {:.3}, {:.3}) and ({:.3}, {:.3}, {:.3}), the pupil {} and {} cm behind the scan's surface. \
         The iris is {IRIS_PER_RADIUS} × the eyeball's radius in radius ({} cm across on the left; a human \
         iris is about 11 mm across on a 12 mm-radius eyeball: the FAPU's IRISD0, the lids' distance, is \
         only 0.53 cm on this scan), the pupil a third of it; the pupil's \
         centre (the cap's pole) is feature point 3.5 / 3.6, and it and the pupil's edge ring are \
         `rig.pupil_l`/`pupil_r` (FAP29/30). The scan's painted eye surface inside each opening ({} and {} \
         positions) is pushed {PUSH_BEHIND} cm behind the eyeball where the eyeball lies, so the eyeball shows \
         through the opening; beyond its outline, toward the corners, the scan's surface stays. **Synthetic \
         part:** the eyeball's texture is painted by the program, a {EYE_ROWS}-pixel tile under the tongue's \
         strip (polar about the pupil: pupil, iris, a darker limbus, off-white sclera); the iris's hue is the \
         photo's: the mean of the scan's eye surface within 3 mm of the eyes' centres and at least 0.5 mm below them \
         (he looks down, so the photographed iris lies there), brightened to {IRIS_BRIGHTNESS} in its brightest \
         channel (the photographed eyes lie in the brows' shadow): RGB ({}, {}, {}).\n\n",
        el.vertices.len(),
        f(el.radius as f32),
        f(er.radius as f32),
        el.centre.x,
        el.centre.y,
        el.centre.z,
        er.centre.x,
        er.centre.y,
        er.centre.z,
        f(el.below_front as f32),
        f(er.below_front as f32),
        f((2.0 * el.iris) as f32),
        el.pushed,
        er.pushed,
        b.eyes.iris_rgb[0],
        b.eyes.iris_rgb[1],
        b.eyes.iris_rgb[2]
    );
    s += &format!(
        "**How the lids close.** The face defines both corners of each eye (3.7/3.11, 3.8/3.12), so the engine \
         moves each lid by `√(1 − t²)` between them (`deform` module doc): on the {} cm wide eye, FAP19/20 = 1024 \
         (one IRISD0, {} cm here: the scan's lids are low, he looks down a little) brings the whole upper lid \
         down onto the lower one, not only its middle.\n\n",
        f(p("3.7").x - p("3.11").x),
        f(irisd)
    );
    s += &format!(
        "**Jaw.** The hinge is on the midline, at the height of jaw landmarks 1 and 15 (below the ears) and 1 cm \
         behind them: ({:.3}, {:.3}, {:.3}). The jaw holds {} positions: the lower-lip copies of the cut, the \
         cavity's lower row, and every position below an edge that follows the cut's line between the lip corners, \
         runs down and out beside them with slope {JAW_SIDE_SLOPE} (so the cheeks beside the mouth stay and the \
         stretch falls along the marionette lines), and rises behind the corners' depth towards 1 cm under the hinge, down to 2 cm under the chin and not behind \
         the hinge.\n\n",
        b.jaw.0[0],
        b.jaw.0[1],
        b.jaw.0[2],
        b.jaw.1.len()
    );
    s += &format!(
        "**Head.** The neck pivot 7.1 is a position of its own that no triangle uses, on the midline 1 cm above \
         the chin and 1 cm behind halfway between the chin and jaw landmarks 0/16: ({:.3}, {:.3}, {:.3}).\n\n",
        b.head_pivot[0], b.head_pivot[1], b.head_pivot[2]
    );
    s += "**Regions.**\n\n| region | FAPs | positions |\n|---|---|---|\n";
    for r in &m.regions {
        let faps: Vec<String> = r.faps.iter().map(|f| f.to_string()).collect();
        s += &format!("| `{}` | {} | {} |\n", r.name, faps.join(", "), r.vertices.len());
    }
    s += "\n`upper_lip`: positions between the corners (0.3 cm beyond), above the cut up to 85 % of the way to the \
          nose base, plus the cut's upper copies and the cavity's upper and back rows. `lower_lip`: below the cut \
          down to 70 % of the way to the chin, plus the lower copies and the cavity's lower row. `skin`: everything \
          but the eye openings and the cavity, for the brow, cheek and nose FAPs (FAP39–42 puff and lift the cheeks \
          about 5.1–5.4 over 0.35 ES0). `corners`: the skin, the lips and the cavity's rows, for the lip corners. \
          The other FAPs (jaw thrust and shift, chin) may move any position within their radius.\n\n";
    let _ = (REGION_FAPS, SKIN_FAPS);
    let na: Vec<String> = NOT_ANIMATED.iter().map(|f| f.to_string()).collect();
    s += &format!(
        "**Animates.** Every low-level FAP but {}: the eyeballs' thrust (the lids would have to follow) and \
         the ears (under the hair).\n\n",
        na.join(", ")
    );
    s += "## Feature points\n\n| point | rule | x | y | z |\n|---|---|---|---|---|\n";
    let rules = [
        ("2.1", "position nearest landmark 8 (bottom of the chin)"),
        ("2.2", "upper copy of the cut position nearest the midpoint of 62/66"),
        ("2.3", "lower copy of the same"),
        ("2.4", "the cut's left corner (= 8.3)"),
        ("2.5", "the cut's right corner (= 8.4)"),
        ("2.6", "upper copy of the cut position nearest the midpoint of 63/65"),
        ("2.7", "upper copy of the cut position nearest the midpoint of 61/67"),
        ("2.8", "lower copy of 2.6's cut position"),
        ("2.9", "lower copy of 2.7's cut position"),
        ("2.10", "front-most position within 4 mm (seen from the front) of 40 % of the way from 2.1 to 8.2"),
        ("3.1", "nearest the midpoint of 43/44 (left upper lid)"),
        ("3.2", "nearest the midpoint of 37/38"),
        ("3.3", "nearest the midpoint of 46/47 (left lower lid)"),
        ("3.4", "nearest the midpoint of 40/41"),
        ("3.5", "the left eyeball's pole, in front of the centre of 42–47 (left pupil)"),
        ("3.6", "the right eyeball's pole, in front of the centre of 36–41"),
        ("3.7", "nearest 45 (left eye, outer corner)"),
        ("3.8", "nearest 36"),
        ("3.11", "nearest 42 (left eye, inner corner)"),
        ("3.12", "nearest 39"),
        ("4.1", "nearest 22 (left brow, inner)"),
        ("4.2", "nearest 21"),
        ("4.3", "nearest 24 (left brow, middle)"),
        ("4.4", "nearest 19"),
        ("4.5", "nearest 26 (left brow, outer)"),
        ("4.6", "nearest 17"),
        ("5.1", "front-most within 4 mm of x halfway from 54 to jaw 12, y halfway from 54 to 33"),
        ("5.2", "the same from 48 and jaw 4"),
        ("5.3", "front-most within 4 mm of x of 46, y 45 % of the way from the lower lid (46/47) to 33"),
        ("5.4", "the same from 40 and 40/41"),
        ("6.1", "the tongue grid's middle column, front row (tip)"),
        ("6.2", "the middle column, last row but one (body)"),
        ("6.3", "the left column (+x), middle row (left border)"),
        ("6.4", "the right column, middle row"),
        ("7.1", "a position of its own (see Head)"),
        ("8.1", "nearest 51 (upper lip, middle)"),
        ("8.2", "nearest 57 (lower lip, middle)"),
        ("8.3", "the cut's left corner, nearest 54"),
        ("8.4", "the cut's right corner, nearest 48"),
        ("8.5", "nearest the midpoint of 52/53"),
        ("8.6", "nearest the midpoint of 49/50"),
        ("8.7", "nearest the midpoint of 55/56"),
        ("8.8", "nearest the midpoint of 58/59"),
        ("9.1", "nearest 35 (left nostril)"),
        ("9.2", "nearest 31"),
        ("9.3", "nearest 30 (nose tip)"),
        ("9.15", "nearest 33 (nose base)"),
    ];
    for (name, rule) in rules {
        let q = p(name);
        s += &format!("| {name} | {rule} | {} | {} | {} |\n", f(q.x), f(q.y), f(q.z));
    }
    s += "\n## FAPU\n\n| FAPU | from | cm |\n|---|---|---|\n";
    s += &format!("| IRISD0 | 3.1.y − 3.3.y | {} |\n", f(irisd));
    s += &format!("| ES0 | 3.5.x − 3.6.x | {} |\n", f(es));
    s += &format!("| ENS0 | 3.5.y − 9.15.y | {} |\n", f(ens));
    s += &format!("| MNS0 | 9.15.y − 2.2.y | {} |\n", f(mns));
    s += &format!("| MW0 | 8.3.x − 8.4.x | {} |\n", f(mw));
    s += "\n## PERIs\n\n";
    s += "The library of `tools/photo-peris`, built by the converter (so it needs the photo frames too: \
          `tools/assets/landmarks.py --cache target/assets-cache` puts them in the cache). The scan's texture \
          is two photographs of the head, one from each side, joined at the face's middle: the mesh takes the \
          face's right half from the left photograph and its left half from the right one. Each photograph was \
          landmarked on its own (`tools/assets/landmarks/james-texture-a.json`, `-b.json`: \
          `landmarks.py --image assets/faces/james/texture.jpg --crop 0,0,532,600`, and `--crop 532,0,492,600`), \
          so each holds a whole face's 468 landmarks. A region on one side of the face is built on the \
          photograph that sees that side best (where that eye is widest); a region across the middle (the \
          forehead, the glabella) is built once on each, as `NAME_r` and `NAME_l`, each serving the half of the \
          face the mesh takes from that photograph. Anchors are feature points inside the same photograph.\n\n";
    s += "Before the ratio, both frames are softened by a Gaussian of 0.025 eye widths (two video frames never \
          align to the pixel, and their pores and stubble would leave a mottle), the expressive frame's broad \
          shading is matched to the neutral one's (a Gaussian of 0.4 eye widths: the clips' lighting and exposure change between frames, which would otherwise show \
          as a lighter or darker patch), and a photo PERI never lightens the skin more than 1.15× (brighter is a \
          video frame's glint on stubble). **Synthetic parts**, said so by `source`/`side_source` in `face.json` \
          and `facecast model inspect`: the forehead (none of the clips raises the brows, so its furrows are \
          painted on this texture: four, between the brows' top and the face outline's top, a lit ridge above \
          each, fading out over hair, then built with the same five steps) and the smile creases' side views (no clip is filmed from \
          the side: the side view is the front photo ratio with its log deepened 1.35×, the crease seen at an \
          angle).\n\n";
    s += &photo_peris::readme_section(peris);
    s += "\n## Licence\n\nThe scan (mesh, texture, landmarks) is part of menpo3d, © the menpo team, BSD-3-Clause: \
          see `LICENSE.txt`. The conversion program is facecast's (MIT OR Apache-2.0).\n";
    s
}
