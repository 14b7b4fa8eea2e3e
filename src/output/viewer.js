"use strict";
// xsect 3D curve viewer: canvas 2D with an orthographic projection, so every
// cubic Bezier segment projects to a cubic Bezier segment (drawn exactly).
(function () {
  var status = document.getElementById("status");
  var tip = document.getElementById("tip");
  var canvas = document.getElementById("view");
  var ctx = canvas.getContext("2d");
  var O = window.XO || [0, 0, 0];
  var slices = window.XS || [];
  var nCurves = 0, nHoles = 0, nCarried = 0;
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  function grow(x, y, z) {
    if (x < lo[0]) lo[0] = x; if (y < lo[1]) lo[1] = y; if (z < lo[2]) lo[2] = z;
    if (x > hi[0]) hi[0] = x; if (y > hi[1]) hi[1] = y; if (z > hi[2]) hi[2] = z;
  }
  // hover samples: 6 per Bezier segment, de Casteljau
  slices.forEach(function (s) {
    s.L.forEach(function (l) {
      nCurves++; if (l.h) nHoles++; if (l.c) nCarried++;
      var b = l.b, smp = [];
      for (var i = 0; i + 3 < b.length / 3; i += 3) {
        for (var k = 0; k < 6; k++) {
          var t = k / 6, u = 1 - t;
          var w0 = u * u * u, w1 = 3 * u * u * t, w2 = 3 * u * t * t, w3 = t * t * t;
          for (var d = 0; d < 3; d++) {
            smp.push(w0 * b[3 * i + d] + w1 * b[3 * i + 3 + d] + w2 * b[3 * i + 6 + d] + w3 * b[3 * i + 9 + d]);
          }
        }
      }
      for (var j = 0; j < b.length; j += 3) grow(b[j], b[j + 1], b[j + 2]);
      l.smp = smp;
    });
  });
  if (!isFinite(lo[0])) { lo = [0, 0, 0]; hi = [1, 1, 1]; }
  var C = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  var R = Math.max(1e-9, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
  var yaw = -0.6, pitch = 0.5, zoom = 1, pan = [0, 0];
  var hover = -1, pointsOf = -1;
  var M = [1, 0, 0, 0, 1, 0, 0, 0, 1], W = 0, H = 0, S = 1;

  function matrix() {
    var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    // view: z up in the model, rotate about z by yaw, then tilt by pitch
    M = [cy, -sy, 0,
         sy * sp, cy * sp, cp,
         sy * cp, cy * cp, -sp];
    S = zoom * Math.min(W, H) / (2.2 * R);
  }
  function px(x, y, z) {
    var a = x - C[0], b = y - C[1], c = z - C[2];
    return [W / 2 + pan[0] + S * (M[0] * a + M[1] * b + M[2] * c),
            H / 2 + pan[1] - S * (M[3] * a + M[4] * b + M[5] * c)];
  }
  function resize() {
    var r = window.devicePixelRatio || 1;
    W = canvas.clientWidth; H = canvas.clientHeight;
    canvas.width = Math.round(W * r); canvas.height = Math.round(H * r);
    ctx.setTransform(r, 0, 0, r, 0, 0);
  }
  function drawLoop(l, colour, width) {
    var b = l.b;
    ctx.beginPath();
    var p = px(b[0], b[1], b[2]);
    ctx.moveTo(p[0], p[1]);
    for (var i = 3; i + 8 < b.length; i += 9) {
      var c1 = px(b[i], b[i + 1], b[i + 2]), c2 = px(b[i + 3], b[i + 4], b[i + 5]), e = px(b[i + 6], b[i + 7], b[i + 8]);
      ctx.bezierCurveTo(c1[0], c1[1], c2[0], c2[1], e[0], e[1]);
    }
    ctx.strokeStyle = colour; ctx.lineWidth = width;
    ctx.stroke();
  }
  function draw() {
    matrix();
    ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
    // axes
    var o = px(lo[0], lo[1], lo[2]);
    var ax = [[hi[0], lo[1], lo[2], "#c44", "x"], [lo[0], hi[1], lo[2], "#4a4", "y"], [lo[0], lo[1], hi[2], "#44c", "z"]];
    ctx.font = "12px sans-serif";
    ax.forEach(function (a) {
      var e = px(a[0], a[1], a[2]);
      ctx.beginPath(); ctx.moveTo(o[0], o[1]); ctx.lineTo(e[0], e[1]);
      ctx.strokeStyle = a[3]; ctx.lineWidth = 1; ctx.stroke();
      ctx.fillStyle = a[3]; ctx.fillText(a[4], e[0] + 3, e[1] - 3);
    });
    slices.forEach(function (s, si) {
      if (si === hover) return;
      s.L.forEach(function (l) { drawLoop(l, l.c ? "#9467bd" : l.h ? "#1f77b4" : "#d62728", 1.2); });
    });
    if (hover >= 0) slices[hover].L.forEach(function (l) { drawLoop(l, "#ff9800", 3); });
    if (pointsOf >= 0 && slices[pointsOf]) {
      var s = slices[pointsOf], P = s.P;
      ctx.fillStyle = "#555555";
      for (var i = 0; i + 1 < P.length; i += 2) {
        var x = s.o[0] + s.u[0] * P[i] + s.v[0] * P[i + 1];
        var y = s.o[1] + s.u[1] * P[i] + s.v[1] * P[i + 1];
        var z = s.o[2] + s.u[2] * P[i] + s.v[2] * P[i + 1];
        var q = px(x, y, z);
        ctx.fillRect(q[0] - 1, q[1] - 1, 2, 2);
      }
    }
  }
  var pending = false;
  function redraw() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(function () { pending = false; draw(); });
  }
  function nearest(mx, my) {
    var best = -1, bd = 64;
    slices.forEach(function (s, si) {
      s.L.forEach(function (l) {
        var q = l.smp;
        for (var i = 0; i < q.length; i += 3) {
          var p = px(q[i], q[i + 1], q[i + 2]);
          var d = (p[0] - mx) * (p[0] - mx) + (p[1] - my) * (p[1] - my);
          if (d < bd) { bd = d; best = si; }
        }
      });
    });
    return best;
  }
  var drag = null;
  canvas.addEventListener("mousedown", function (e) { drag = [e.clientX, e.clientY, e.shiftKey || e.button === 2]; });
  window.addEventListener("mouseup", function () { drag = null; });
  canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  canvas.addEventListener("mousemove", function (e) {
    var r = canvas.getBoundingClientRect(), mx = e.clientX - r.left, my = e.clientY - r.top;
    if (drag) {
      var dx = e.clientX - drag[0], dy = e.clientY - drag[1];
      drag[0] = e.clientX; drag[1] = e.clientY;
      if (drag[2]) { pan[0] += dx; pan[1] += dy; }
      else { yaw += dx * 0.01; pitch = Math.max(-1.57, Math.min(1.57, pitch + dy * 0.01)); }
      redraw();
      return;
    }
    hoverAt(e.clientX, e.clientY, mx, my);
  });
  // hover search is throttled to one per animation frame
  var hoverPending = null;
  function hoverAt(cx, cy, mx, my) {
    var first = hoverPending === null;
    hoverPending = [cx, cy, mx, my];
    if (first) requestAnimationFrame(function () {
      var q = hoverPending; hoverPending = null;
      hoverNow(q[0], q[1], q[2], q[3]);
    });
  }
  function short(x) { return String(+x.toPrecision(7)); }
  function hoverNow(cx, cy, mx, my) {
    var h = nearest(mx, my);
    if (h !== hover) { hover = h; draw(); }
    if (h >= 0) {
      var s = slices[h];
      tip.style.display = "block";
      tip.style.left = (cx + 14) + "px"; tip.style.top = (cy + 10) + "px";
      tip.textContent = "slice " + s.s + "  t in [" + short(s.r[0]) + ", " + short(s.r[1]) + ") " + (window.XU || "") +
        "  " + s.L.length + " loop(s)";
    } else tip.style.display = "none";
  }
  canvas.addEventListener("mouseleave", function () { tip.style.display = "none"; hover = -1; redraw(); });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    zoom *= Math.exp(-e.deltaY * 0.0015);
    redraw();
  }, { passive: false });
  canvas.addEventListener("click", function () {
    if (hover >= 0) { sel.value = String(hover); pointsOf = document.getElementById("pts").checked ? hover : -1; redraw(); }
  });
  var sel = document.getElementById("slice");
  slices.forEach(function (s, si) {
    var opt = document.createElement("option");
    opt.value = String(si); opt.textContent = "slice " + s.s + " (" + s.P.length / 2 + " pts)";
    sel.appendChild(opt);
  });
  if (slices.length) sel.value = String(Math.floor(slices.length / 2));
  function syncPoints() { pointsOf = document.getElementById("pts").checked ? parseInt(sel.value, 10) : -1; redraw(); }
  sel.addEventListener("change", syncPoints);
  document.getElementById("pts").addEventListener("change", syncPoints);
  function view(y, p) { yaw = y; pitch = p; zoom = 1; pan = [0, 0]; redraw(); }
  document.getElementById("v-iso").addEventListener("click", function () { view(-0.6, 0.5); });
  document.getElementById("v-top").addEventListener("click", function () { view(0, 1.5707963); });
  document.getElementById("v-front").addEventListener("click", function () { view(0, 0); });
  document.getElementById("v-side").addEventListener("click", function () { view(-1.5707963, 0); });
  window.addEventListener("resize", function () { resize(); redraw(); });
  resize();
  draw();
  status.textContent = slices.length + " slices, " + nCurves + " curves (" + nHoles + " holes" +
    (nCarried ? ", " + nCarried + " carried from other slices" : "") + ")";
  status.title = "drag: rotate, shift/right-drag: pan, wheel: zoom, hover: slice, click: select its points";
  document.body.setAttribute("data-xsect", "rendered " + nCurves + " curves");

  // "#selftest": drive hover, rotation, zoom and the points toggle with
  // synthetic events and report the outcome in the DOM (used by the tests).
  if (location.hash === "#selftest" && slices.length) {
    var out = [], si = Math.floor(slices.length / 2), l0 = slices[si].L[0];
    if (l0) {
      var rc = canvas.getBoundingClientRect(), q0 = px(l0.smp[0], l0.smp[1], l0.smp[2]);
      hoverNow(rc.left + q0[0], rc.top + q0[1], q0[0], q0[1]);
      out.push("hover=" + (hover >= 0 ? slices[hover].s : "none"));
      out.push("tip=" + tip.textContent);
    }
    var y0 = yaw;
    canvas.dispatchEvent(new MouseEvent("mousedown", { clientX: 100, clientY: 100, bubbles: true }));
    canvas.dispatchEvent(new MouseEvent("mousemove", { clientX: 160, clientY: 100, bubbles: true }));
    window.dispatchEvent(new MouseEvent("mouseup", {}));
    out.push("rotated=" + (yaw !== y0));
    var z0 = zoom;
    canvas.dispatchEvent(new WheelEvent("wheel", { deltaY: -100, bubbles: true, cancelable: true }));
    out.push("zoomed=" + (zoom > z0));
    var box = document.getElementById("pts");
    box.checked = true; box.dispatchEvent(new Event("change"));
    out.push("points=" + (pointsOf >= 0 ? slices[pointsOf].s + ":" + slices[pointsOf].P.length / 2 : "none"));
    draw();
    document.body.setAttribute("data-selftest", out.join(";"));
  }
})();
