// The studio's gaze check, shared by drive-studio.mjs (the james face) and drive-gaze.mjs (any
// face the server serves).

/**
 * An in-page expression (source text): the studio's own face with the eyes turned (FAP23/24 at
 * +30 000 AU, to the face's left, then −30 000) against them straight: per half of the image
 * (each eye), how many pixels change, and how far the iris moves along x (the centroid of what
 * darkened less that of what lightened). `{ pixels, left: [eye, eye], right: [eye, eye] }`.
 */
export const GAZE = `(() => {
  const S = facecastStudio;
  const look = (v) => { S.setFap(23, v); S.setFap(24, v); return S.pixels(); };
  const straight = look(0);
  const { width: w, height: h } = straight;
  const turned = (p) => [0, 1].map((half) => {
    const sums = [[0, 0], [0, 0]];
    let changed = 0;
    for (let y = 0; y < h; y++) {
      for (let x = half * w / 2; x < (half + 1) * w / 2; x++) {
        const i = 4 * (y * w + x);
        const d = (p.data[i] + p.data[i + 1] + p.data[i + 2]
          - straight.data[i] - straight.data[i + 1] - straight.data[i + 2]) / 3;
        if (d === 0) continue;
        changed++;
        const s = sums[d > 0 ? 1 : 0];
        s[0] += Math.abs(d) * x; s[1] += Math.abs(d);
      }
    }
    return { changed, shift: changed ? sums[0][0] / sums[0][1] - sums[1][0] / sums[1][1] : 0 };
  });
  const left = turned(look(30000));
  const right = turned(look(-30000));
  look(0);
  return { pixels: w * h, left, right };
})()`;
