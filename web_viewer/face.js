// Kansei Face — the shared face model drawn on a 2-D canvas.
// Mirrors streamer/face/{model,geometry,render}.py: same points, same Catmull-Rom curves,
// same painting order, same clamping of AU values. Keep the two in step.
"use strict";

(function (global) {
  const CIRCLE_SEGMENTS = 48;

  // Uniform Catmull-Rom through pts ([[x, y], ...]); same rule as geometry.sample_curve.
  function sampleCurve(pts, closed, smooth, samples) {
    const n = pts.length;
    if (!smooth || n < 3) return pts.slice();
    const padded = closed
      ? [pts[n - 1], ...pts, pts[0], pts[1]]
      : [pts[0], ...pts, pts[n - 1]];
    const segments = closed ? n : n - 1;
    const out = [];
    for (let i = 0; i < segments; i++) {
      const [p0, p1, p2, p3] = [padded[i], padded[i + 1], padded[i + 2], padded[i + 3]];
      for (let s = 0; s < samples; s++) {
        const t = s / samples, t2 = t * t, t3 = t2 * t;
        const b0 = 0.5 * (-t3 + 2 * t2 - t);
        const b1 = 0.5 * (3 * t3 - 5 * t2 + 2);
        const b2 = 0.5 * (-3 * t3 + 4 * t2 + t);
        const b3 = 0.5 * (t3 - t2);
        out.push([
          b0 * p0[0] + b1 * p1[0] + b2 * p2[0] + b3 * p3[0],
          b0 * p0[1] + b1 * p1[1] + b2 * p2[1] + b3 * p3[1],
        ]);
      }
    }
    if (!closed) out.push(pts[n - 1]);
    return out;
  }

  // One AU value -> a number in 0..1 (NaN, non-numbers -> 0), like model.clean_au.
  function clamp01(value) {
    if (typeof value !== "number" || !Number.isFinite(value)) return 0;
    return Math.min(1, Math.max(0, value));
  }

  // Known AUs only, every one present; bad values clamped, unknown names dropped.
  function cleanAu(model, au) {
    const out = {};
    for (const name of Object.keys(model.aus)) out[name] = 0;
    if (au && typeof au === "object") {
      for (const [name, value] of Object.entries(au)) {
        if (Object.prototype.hasOwnProperty.call(out, name)) out[name] = clamp01(value);
      }
    }
    return out;
  }

  const VISEMES = ["A", "I", "U", "E", "O"];
  const HEAD_AXES = ["yaw", "pitch", "roll"];
  const GAZE_AXES = ["yaw", "pitch"];

  // Finite angles in degrees per axis (anything else 0), like model.clean_angles.
  function cleanAngles(angles, axes) {
    const out = {};
    for (const axis of axes) {
      const v = angles && typeof angles === "object" ? angles[axis] : undefined;
      out[axis] = typeof v === "number" && Number.isFinite(v) ? v : 0;
    }
    return out;
  }

  function cleanVisemes(visemes) {
    const out = {};
    for (const name of VISEMES) out[name] = clamp01(visemes && typeof visemes === "object" ? visemes[name] : 0);
    return out;
  }

  function addMoves(pts, moves, level) {
    for (const [p, d] of Object.entries(moves || {})) {
      pts[p][0] += level * d[0];
      pts[p][1] += level * d[1];
    }
  }

  function look(model, pts, gaze) {
    const spec = model.gaze;
    if (!spec) return;
    const a = cleanAngles(gaze, GAZE_AXES);
    const share = {};
    for (const axis of GAZE_AXES) share[axis] = Math.max(-1, Math.min(1, a[axis] / spec.range[axis]));
    if (share.yaw === 0 && share.pitch === 0) return;
    for (const g of spec.groups) {
      const dx = share.yaw * g.yaw[0] + share.pitch * g.pitch[0];
      const dy = share.yaw * g.yaw[1] + share.pitch * g.pitch[1];
      for (const p of g.points) { pts[p][0] += dx; pts[p][1] += dy; }
    }
  }

  // Depth of posed points (the ellipsoid where each point is now, plus its offset) and
  // rotation shares, as HeadSpec.depth / follow in model.py.
  function depthOf(model, pts) {
    const h = model.head;
    const [cx, cy] = h.ellipsoid.center, [rx, ry, rz] = h.ellipsoid.radii;
    const out = {};
    for (const [name, p] of Object.entries(pts)) {
      const u = (p[0] - cx) / rx, v = (p[1] - cy) / ry;
      out[name] = rz * Math.sqrt(Math.max(0, 1 - u * u - v * v)) + ((h.depth || {})[name] || 0);
    }
    return out;
  }

  // Same terms, same order as model._rotate.
  function turn(model, pts, head) {
    const h = model.head;
    const a = cleanAngles(head, HEAD_AXES);
    const lim = h.limit_degrees === undefined ? 45 : h.limit_degrees;
    const rad = (v) => Math.max(-lim, Math.min(lim, v)) * (Math.PI / 180);  // as math.radians
    const yaw0 = rad(a.yaw), pitch0 = rad(a.pitch), roll0 = rad(a.roll);
    if (yaw0 === 0 && pitch0 === 0 && roll0 === 0) return;
    const depth = depthOf(model, pts);
    const follow = h.follow || {};
    const [px, py, pz] = h.pivot;
    for (const [name, p] of Object.entries(pts)) {
      const share = follow[name] === undefined ? 1 : follow[name];
      const yaw = yaw0 * share, pitch = pitch0 * share, roll = roll0 * share;
      let x = p[0] - px, y = p[1] - py, z = depth[name] - pz;
      const cy = Math.cos(yaw), sy = Math.sin(yaw);
      [x, z] = [x * cy + z * sy, z * cy - x * sy];
      const cp = Math.cos(pitch), sp = Math.sin(pitch);
      y = y * cp - z * sp;
      const cr = Math.cos(roll), sr = Math.sin(roll);
      [x, y] = [x * cr - y * sr, x * sr + y * cr];
      p[0] = x + px;
      p[1] = y + py;
    }
  }

  // Posed points and overlay activations for cleaned AU levels and motion
  // ({head, gaze, visemes} as in a frame; optional).
  function pose(model, au, motion) {
    const levels = cleanAu(model, au);
    const pts = {};
    for (const [name, xy] of Object.entries(model.points)) pts[name] = [xy[0], xy[1]];
    const overlays = {};
    for (const name of Object.keys(model.overlays || {})) overlays[name] = 0;
    for (const [name, level] of Object.entries(levels)) {
      if (level <= 0) continue;
      const action = model.aus[name];
      addMoves(pts, action.moves, level);
      for (const [o, w] of Object.entries(action.overlays || {})) overlays[o] += level * w;
    }
    if (motion) {
      const weights = cleanVisemes(motion.visemes);
      for (const name of VISEMES) {
        if (weights[name] > 0 && model.visemes && model.visemes[name]) {
          addMoves(pts, model.visemes[name].moves, weights[name]);
        }
      }
      look(model, pts, motion.gaze);
    }
    for (const c of model.constraints || []) {
      if (pts[c.point][1] > pts[c.not_below][1]) pts[c.point][1] = pts[c.not_below][1];
    }
    if (motion && model.head) turn(model, pts, motion.head);
    for (const o of Object.keys(overlays)) overlays[o] = Math.min(1, Math.max(0, overlays[o]));
    return { pts, overlays };
  }

  function outline(model, shape, pts) {
    if (shape.kind === "circle") {
      const [cx, cy] = pts[shape.center];
      const out = [];
      for (let i = 0; i < CIRCLE_SEGMENTS; i++) {
        const a = (i * 2 * Math.PI) / CIRCLE_SEGMENTS;
        out.push([cx + shape.radius * Math.cos(a), cy + shape.radius * Math.sin(a)]);
      }
      return out;
    }
    const samples = (model.curve && model.curve.samples_per_segment) || 8;
    return sampleCurve(shape.points.map((p) => pts[p]), !!shape.closed, !!shape.smooth, samples);
  }

  function tracePath(ctx, poly, closed) {
    ctx.beginPath();
    ctx.moveTo(poly[0][0], poly[0][1]);
    for (let i = 1; i < poly.length; i++) ctx.lineTo(poly[i][0], poly[i][1]);
    if (closed) ctx.closePath();
  }

  // A soft-edged shape, blurred on a small offscreen canvas and scaled up: a CSS blur filter
  // on the full canvas costs tens of milliseconds per frame in software rendering. Same idea
  // as render._soften in Python (blurs wider than BLUR_SIGMA_AT_FULL_RES px are downscaled).
  const BLUR_SIGMA_AT_FULL_RES = 3;
  let softCanvas = null;

  function drawSoft(ctx, shape, poly, closed, tf) {
    const sigma = shape.blur * tf.scale;
    const factor = Math.max(1, sigma / BLUR_SIGMA_AT_FULL_RES);
    const margin = 3 * sigma + (shape.width || 0) * tf.scale + 2;
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const [x, y] of poly) {
      const px = x * tf.scale + tf.dx, py = y * tf.scale + tf.dy;
      x0 = Math.min(x0, px); y0 = Math.min(y0, py); x1 = Math.max(x1, px); y1 = Math.max(y1, py);
    }
    x0 = Math.floor(x0 - margin); y0 = Math.floor(y0 - margin);
    x1 = Math.ceil(x1 + margin); y1 = Math.ceil(y1 + margin);
    const w = Math.max(1, Math.ceil((x1 - x0) / factor));
    const h = Math.max(1, Math.ceil((y1 - y0) / factor));
    if (!softCanvas) softCanvas = document.createElement("canvas");
    if (softCanvas.width < w || softCanvas.height < h) {
      softCanvas.width = Math.max(softCanvas.width, w);
      softCanvas.height = Math.max(softCanvas.height, h);
    }
    const off = softCanvas.getContext("2d");
    off.setTransform(1, 0, 0, 1, 0, 0);
    off.filter = "none";
    off.clearRect(0, 0, softCanvas.width, softCanvas.height);
    off.filter = `blur(${sigma / factor}px)`;
    const k = tf.scale / factor;
    off.setTransform(k, 0, 0, k, (tf.dx - x0) / factor, (tf.dy - y0) / factor);
    off.lineCap = "round";
    off.lineJoin = "round";
    tracePath(off, poly, closed);
    if (shape.fill) { off.fillStyle = shape.fill; off.fill(); }
    if (shape.stroke) { off.strokeStyle = shape.stroke; off.lineWidth = shape.width; off.stroke(); }
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(softCanvas, 0, 0, w, h, x0, y0, w * factor, h * factor);
  }

  // Device pixels per model unit when the face fills `canvas` (its viewbox fitted, centred).
  function scaleOf(canvas, model) {
    const [, , vw, vh] = model.coordinates.viewbox;
    return Math.min(canvas.width / vw, canvas.height / vh);
  }

  // How far a point may move, in device pixels, and an overlay change, in steps of 8-bit
  // alpha, before a pose draws another picture: a face at rest still drifts (head, gaze)
  // by hundredths of a pixel a frame, and drawing it again costs a software-rendered
  // canvas (an OBS browser source) a third of a core at 60 fps for nothing to see.
  const SAME_PIXELS = 0.25;
  const SAME_ALPHA = 1 / 255;

  // Whether poses `a` and `b` ({pts, overlays} from pose) draw the same picture at `scale`.
  function samePicture(a, b, scale) {
    if (!a || !b) return false;
    for (const [name, p] of Object.entries(a.pts)) {
      const q = b.pts[name];
      if (!q || Math.abs(p[0] - q[0]) * scale >= SAME_PIXELS
          || Math.abs(p[1] - q[1]) * scale >= SAME_PIXELS) return false;
    }
    for (const [name, v] of Object.entries(a.overlays)) {
      const w = b.overlays[name];
      if (w === undefined || Math.abs(v - w) >= SAME_ALPHA) return false;
    }
    return true;
  }

  // Draw the face for `au` (and optional `motion`: {head, gaze, visemes}) into the whole
  // canvas (device pixels). `background` null = transparent.
  function drawFace(ctx, model, au, background, motion) {
    drawPose(ctx, model, pose(model, au, motion), background);
  }

  // Draw a pose (from pose) as drawFace does.
  function drawPose(ctx, model, posed, background) {
    const W = ctx.canvas.width, H = ctx.canvas.height;
    const [vx, vy, vw, vh] = model.coordinates.viewbox;
    const scale = scaleOf(ctx.canvas, model);
    const dx = (W - vw * scale) / 2 - vx * scale;
    const dy = (H - vh * scale) / 2 - vy * scale;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, W, H);
    if (background) {
      ctx.fillStyle = background;
      ctx.fillRect(0, 0, W, H);
    }
    ctx.setTransform(scale, 0, 0, scale, dx, dy);
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    const { pts, overlays } = posed;
    const closedPaths = {};
    for (const shape of model.shapes) {
      const poly = outline(model, shape, pts);
      const closed = shape.kind === "circle" || !!shape.closed;
      if (shape.kind === "path" && shape.closed) closedPaths[shape.name] = poly;
      const opacity = shape.opacity === undefined ? 1 : shape.opacity;
      const alpha = opacity * (shape.overlay ? overlays[shape.overlay] || 0 : 1);
      if (alpha < 1 / 255) continue;
      ctx.save();
      if (shape.clip) {
        tracePath(ctx, closedPaths[shape.clip], true);
        ctx.clip();
      }
      ctx.globalAlpha = alpha;
      if (shape.blur) {
        drawSoft(ctx, shape, poly, closed, { scale, dx, dy });
        ctx.restore();
        continue;
      }
      tracePath(ctx, poly, closed);
      if (shape.fill) {
        ctx.fillStyle = shape.fill;
        ctx.fill();
      }
      if (shape.stroke) {
        ctx.strokeStyle = shape.stroke;
        ctx.lineWidth = shape.width;
        ctx.stroke();
      }
      ctx.restore();
    }
  }

  global.KanseiFace = {
    sampleCurve, clamp01, cleanAu, cleanAngles, cleanVisemes, pose, drawFace, drawPose, scaleOf,
    samePicture, SAME_PIXELS,
  };
})(window);
