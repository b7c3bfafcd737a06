// tiptoe animation player: draws the frames embedded in #tiptoe-animation on the canvas #view, in real
// time (each frame shown for data.interval seconds), as tiptoe's GIF writer draws them, placed by the
// layout tiptoe computed (data.layout: the same pixels as the GIF and the SVG).
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("tiptoe-animation").textContent);
  var canvas = document.getElementById("view");
  var ctx = canvas.getContext("2d");
  var slider = document.getElementById("slider");
  var button = document.getElementById("play");
  var clock = document.getElementById("clock");
  var L = data.layout, W = L.width, H = L.height, titleH = L.title_h;
  var frames = data.frames;
  var colors = ["#1f77b4", "#d62728", "#2ca02c"];

  // metres to pixels (Layout::px): one scale for x and y, the view centred in the robot's panel
  var scale = L.scale, cx = L.centre[0], cy = L.centre[1];
  function X(x) { return W / 2 + (x - cx) * scale; }
  function Y(y) { return L.robot_top + L.robot_h / 2 - (y - cy) * scale; }

  function line(x0, y0, x1, y1) { ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke(); }

  function drawPose(p, color, width) {
    ctx.strokeStyle = color; ctx.fillStyle = color; ctx.lineWidth = width; ctx.lineCap = "round";
    p.links.forEach(function (l) { line(X(l[0]), Y(l[1]), X(l[2]), Y(l[3])); });
    p.wheels.forEach(function (w) {
      ctx.beginPath(); ctx.arc(X(w[0]), Y(w[1]), w[2] * scale, 0, 2 * Math.PI); ctx.stroke();
      line(X(w[0]), Y(w[1]), X(w[3]), Y(w[4]));
    });
    var r = L.joint_r;
    p.joints.forEach(function (j) { ctx.beginPath(); ctx.arc(X(j[0]), Y(j[1]), r, 0, 2 * Math.PI); ctx.fill(); });
  }

  // the trace's plot box, spans and ticks (Layout::trace_px)
  var tt = data.trace.t, B = L.trace;
  var t0 = B.t[0], t1 = B.t[1], lo = B.y[0], hi = B.y[1];
  var left = B.left, right = B.right, top = B.top, bottom = B.bottom;
  function TX(t) { return left + (t - t0) / (t1 - t0) * (right - left); }
  function TY(y) { return bottom - (y - lo) / (hi - lo) * (bottom - top); }

  function drawTrace(t) {
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.setLineDash([]);
    ctx.strokeRect(left, top, right - left, bottom - top);
    ctx.fillStyle = "#222"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
    B.t_ticks.forEach(function (tk) { ctx.fillText(tk.text, TX(tk.v), bottom + 13); });
    ctx.textAlign = "right";
    B.y_ticks.forEach(function (yk) { ctx.fillText(yk.text, left - 4, TY(yk.v) + 4); });
    ctx.textAlign = "left";
    data.trace.signals.forEach(function (s, i) {
      ctx.strokeStyle = colors[i % colors.length]; ctx.lineWidth = 2;
      ctx.setLineDash(s.dashed ? [6, 4] : []);
      ctx.beginPath();
      var pen = false;
      for (var j = 0; j < tt.length && tt[j] <= t; j++) {
        if (s.y[j] === null) { pen = false; continue; }
        if (pen) { ctx.lineTo(TX(tt[j]), TY(s.y[j])); } else { ctx.moveTo(TX(tt[j]), TY(s.y[j])); pen = true; }
      }
      ctx.stroke();
      ctx.setLineDash(s.dashed ? [6, 4] : []);
      line(left + 8, top + 12 + 14 * i, left + 26, top + 12 + 14 * i);
      ctx.setLineDash([]);
      ctx.fillStyle = "#222"; ctx.fillText(s.label, left + 30, top + 16 + 14 * i);
    });
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.setLineDash([]);
    line(TX(t), top, TX(t), bottom);
  }

  function draw(k) {
    var f = frames[k];
    ctx.setLineDash([]);
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, W, H);
    ctx.fillStyle = "#222"; ctx.font = "15px sans-serif"; ctx.textAlign = "center";
    ctx.fillText(data.title, W / 2, 18);
    var gy = Y(data.support[1]);
    ctx.strokeStyle = "#6e553c"; ctx.lineWidth = 2; line(0, gy, W, gy);
    ctx.lineWidth = 1;
    for (var x = 0; x < W; x += 12) { line(x, gy, x - 7, gy + 7); }
    if (f.ghost) { drawPose(f.ghost, "#b9b9b9", 3); }
    drawPose(f.robot, "#1f5aa0", 4);
    var sx = X(data.support[0]);
    ctx.fillStyle = "#6e553c"; ctx.beginPath();
    ctx.moveTo(sx, gy); ctx.lineTo(sx - 6, gy + 10); ctx.lineTo(sx + 6, gy + 10); ctx.closePath(); ctx.fill();
    var c = f.robot.com;
    ctx.strokeStyle = "#c81e1e"; ctx.lineWidth = 1; ctx.setLineDash([5, 4]);
    line(X(c[0]), Y(c[1]), X(c[0]), gy); ctx.setLineDash([]);
    ctx.fillStyle = "#fff"; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(X(c[0]), Y(c[1]), 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    ctx.fillStyle = "#c81e1e"; ctx.beginPath(); ctx.arc(X(c[0]), Y(c[1]), 2, 0, 2 * Math.PI); ctx.fill();
    ctx.fillStyle = "#222"; ctx.font = "16px sans-serif"; ctx.textAlign = "left";
    ctx.fillText("t = " + f.t.toFixed(2) + " s", 10, titleH + 20);
    drawTrace(f.t);
    slider.value = k;
    clock.textContent = "t = " + f.t.toFixed(2) + " s, frame " + (k + 1) + " of " + frames.length;
    // the frame shown, for scripts and tests (a page whose script failed has none)
    canvas.setAttribute("data-frame", String(k));
  }

  // playing: frame k0 + floor(elapsed / interval), the clock being performance.now(); one timer wakes
  // the player at each frame's start (a frame changes 10-25 times a second, not at every repaint)
  var playing = false, k = 0, started = 0, k0 = 0, timer = null;
  function tick() {
    timer = null;
    if (!playing) { return; }
    var now = window.performance.now();
    var next = k0 + Math.floor((now - started) / 1000 / data.interval);
    if (next >= frames.length) { started = now; k0 = 0; next = 0; } // loop
    if (next !== k) { k = next; draw(k); }
    var due = started + (k - k0 + 1) * data.interval * 1000;
    timer = window.setTimeout(tick, Math.max(0, due - now));
  }
  function setPlaying(p) {
    playing = p; button.textContent = p ? "pause" : "play";
    if (timer !== null) { window.clearTimeout(timer); timer = null; }
    if (p) { started = window.performance.now(); k0 = k; tick(); }
  }
  button.addEventListener("click", function () { setPlaying(!playing); });
  slider.addEventListener("input", function () { setPlaying(false); k = +slider.value; draw(k); });
  document.addEventListener("keydown", function (e) {
    if (e.key === " ") { setPlaying(!playing); e.preventDefault(); }
    if (e.key === "ArrowRight") { setPlaying(false); k = Math.min(frames.length - 1, k + 1); draw(k); }
    if (e.key === "ArrowLeft") { setPlaying(false); k = Math.max(0, k - 1); draw(k); }
  });
  // ?frame=N (or #N) shows one frame, paused: for screenshots and links to a moment
  var m = /(?:[?&]frame=|#)(\d+)/.exec(window.location.search + window.location.hash);
  draw(0);
  if (m) { k = Math.min(frames.length - 1, +m[1]); draw(k); setPlaying(false); } else { setPlaying(true); }
})();
