"use strict";
(function () {
  var D = JSON.parse(document.getElementById("replay-data").textContent);
  var SVGNS = "http://www.w3.org/2000/svg";
  var K = D.time.length - 1;
  var $ = function (id) { return document.getElementById(id); };
  var view = D.view, w = view[2] - view[0], h = view[3] - view[1];
  var map = $("map");
  // world y points up; SVG y points down: flip inside the world group. vb: the shown part [x, y, w, h] (SVG units = m)
  var full = [view[0], -view[3], w, h], vb = full.slice();
  var rect = map.getBoundingClientRect();  // metres per screen pixel at the full view, for stroke widths and markers
  var scale0 = rect.width > 0 && rect.height > 0 ? Math.max(w / rect.width, h / rect.height) : Math.max(w, h) / 900;
  var scale = scale0;
  $("world").setAttribute("transform", "scale(1,-1)");
  $("attribution").textContent = D.attribution;
  var lanes = $("lanes");
  D.lanes.forEach(function (flat) {
    var pts = [];
    for (var i = 0; i + 1 < flat.length; i += 2) pts.push(flat[i] + "," + flat[i + 1]);
    el("polyline", {points: pts.join(" "), "class": "lane"}, lanes);
  });
  function ptsOf(track, upto) {
    var out = [];
    for (var i = 0; i <= upto && i < track.length; i++) if (track[i][0] !== null) out.push(track[i][0] + "," + track[i][1]);
    return out.join(" ");
  }
  function el(tag, attrs, parent) {
    var e = document.createElementNS(SVGNS, tag);
    for (var a in attrs) e.setAttribute(a, attrs[a]);
    parent.appendChild(e);
    return e;
  }
  function swatch(style, parent) {  // a legend entry's colour (CSS)
    var sw = document.createElement("span");
    sw.className = "sw";
    sw.setAttribute("style", style);
    parent.appendChild(sw);
  }
  // every vehicle (targets, then UAVs) in its own colour: its whole track, its trail, its marker, a legend entry
  D.vehicles.forEach(function (v) {
    el("polyline", {id: v.id + "-track", "class": "track", stroke: v.colour, points: ptsOf(v.pose, K)}, $("tracks"));
    el("polyline", {id: v.id + "-trail", "class": "trail", stroke: v.colour}, $("trails"));
    var marker = el("g", {id: v.id + "-marker"}, $("markers"));
    el("circle", {id: v.id + "-dot", "class": "dot", fill: v.colour, stroke: "#fff"}, marker);
    el("line", {id: v.id + "-head", "class": "head", stroke: v.colour}, marker);
    swatch("background:" + v.colour, $("legend-vehicles"));
    $("legend-vehicles").appendChild(document.createTextNode(v.name));
  });
  var byId = {};
  D.vehicles.forEach(function (v) { byId[v.id] = v; });
  // a team's run (D.zones): every target's zone in its colour and a sight line to the UAV covering it, in place of
  // the one zone (green, orange while the UAV is out of it) and sight line of UAV 0 against target 0
  if (D.zones) {
    $("zone").remove();
    $("sight").remove();
    $("legend-out").hidden = true;
    var legendZones = $("legend-zones");
    legendZones.textContent = "";
    D.zones.forEach(function (z) {
      var c = byId[z.target].colour;
      el("path", {id: z.target + "-zone", "class": "zone", fill: c, stroke: c}, $("zones"));
      el("line", {id: z.target + "-sight", "class": "sight"}, $("sights"));
      swatch("background:" + c + ";opacity:.5", legendZones);
    });
    legendZones.appendChild(document.createTextNode(
      "zone \u03a6(q_j[k]) of each target: filled, a line to the UAV covering it; dashed: not covered"));
  }
  function widths() {  // line widths and marker sizes in screen pixels, whatever the zoom
    var px = function (n) { return (n * scale).toFixed(3); };
    var each = function (sel, f) { Array.prototype.forEach.call(map.querySelectorAll(sel), f); };
    each(".lane", function (e) { e.setAttribute("stroke-width", px(2.2)); });
    each(".track", function (e) { e.setAttribute("stroke-width", px(2)); });
    each(".trail", function (e) { e.setAttribute("stroke-width", px(3.5)); });
    each(".zone", function (e) { e.setAttribute("stroke-width", px(1)); });
    each(".sight", function (e) { e.setAttribute("stroke-width", px(1)); });
    each(".dot", function (e) { e.setAttribute("r", px(7)); e.setAttribute("stroke-width", px(1.5)); });
    each(".head", function (e) { e.setAttribute("stroke-width", px(2.5)); });
  }

  // the scale bar: a round length (1, 2 or 5 x 10^n m) about SCALE_PX pixels long
  var SCALE_PX = 100;
  function scaleBar() {
    var r = map.getBoundingClientRect();
    var mpp = r.width > 0 && r.height > 0 ? Math.max(vb[2] / r.width, vb[3] / r.height) : vb[2] / 900;
    var target = SCALE_PX * mpp, p = Math.pow(10, Math.floor(Math.log(target) / Math.LN10)), m = p;
    [1, 2, 5, 10].forEach(function (f) { if (f * p <= target) m = f * p; });
    $("scalebar-bar").style.width = (m / mpp).toFixed(1) + "px";
    $("scalebar-label").textContent = m >= 1000 ? (m / 1000) + " km" : (m >= 1 ? m : m.toFixed(2)) + " m";
    $("scalebar").dataset.metres = String(m);
  }
  function setView(next) {  // zoom between 1/50 and 4 times the full view
    var z = Math.max(1 / 50, Math.min(4, next[2] / full[2]));
    vb = [next[0] + (next[2] - full[2] * z) / 2, next[1] + (next[3] - full[3] * z) / 2, full[2] * z, full[3] * z];
    map.setAttribute("viewBox", vb.map(function (v) { return v.toFixed(2); }).join(" "));
    scale = scale0 * z;
    widths();
    scaleBar();
    show(Number(slider.value));
  }
  function svgPoint(clientX, clientY) {  // client pixels -> SVG units (m, y down)
    var ctm = map.getScreenCTM(), pt = map.createSVGPoint();
    pt.x = clientX; pt.y = clientY;
    return ctm ? pt.matrixTransform(ctm.inverse()) : {x: vb[0] + vb[2] / 2, y: vb[1] + vb[3] / 2};
  }
  map.addEventListener("wheel", function (ev) {  // zoom about the pointer
    ev.preventDefault();
    var f = Math.exp(Math.max(-1, Math.min(1, ev.deltaY * 0.002))), c = svgPoint(ev.clientX, ev.clientY);
    setView([c.x - (c.x - vb[0]) * f, c.y - (c.y - vb[1]) * f, vb[2] * f, vb[3] * f]);
  }, {passive: false});
  var drag = null;
  map.addEventListener("pointerdown", function (ev) {
    drag = {p: svgPoint(ev.clientX, ev.clientY), vb: vb.slice()};
    if (map.setPointerCapture && ev.pointerId !== undefined) { try { map.setPointerCapture(ev.pointerId); } catch (e) { /* synthetic */ } }
  });
  map.addEventListener("pointermove", function (ev) {  // pan: the point under the pointer stays under it
    if (drag === null) return;
    var p = svgPoint(ev.clientX, ev.clientY);
    setView([vb[0] - (p.x - drag.p.x), vb[1] - (p.y - drag.p.y), vb[2], vb[3]]);
  });
  ["pointerup", "pointercancel"].forEach(function (t) { map.addEventListener(t, function () { drag = null; }); });
  map.addEventListener("dblclick", function () { setView(full); });

  function zonePath(q) {
    var r1 = D.shape.r1, r2 = D.shape.r2, mu = D.shape.mu, axis = q[2] + Math.PI, n = 24, d = [];
    for (var i = 0; i < n; i++) { var a = axis - mu / 2 + mu * i / (n - 1);
      d.push((i ? "L" : "M") + (q[0] + r2 * Math.cos(a)).toFixed(2) + "," + (q[1] + r2 * Math.sin(a)).toFixed(2)); }
    for (var j = n - 1; j >= 0; j--) { var b = axis - mu / 2 + mu * j / (n - 1);
      d.push("L" + (q[0] + r1 * Math.cos(b)).toFixed(2) + "," + (q[1] + r1 * Math.sin(b)).toFixed(2)); }
    return d.join(" ") + " Z";
  }
  function place(prefix, p) {  // a vehicle's marker at pose p (hidden where it has none)
    $(prefix + "-marker").setAttribute("visibility", p[0] === null ? "hidden" : "visible");
    if (p[0] === null) return;
    var dot = $(prefix + "-dot"), head = $(prefix + "-head"), len = 16 * scale;
    dot.setAttribute("cx", p[0]); dot.setAttribute("cy", p[1]);
    head.setAttribute("x1", p[0]); head.setAttribute("y1", p[1]);
    head.setAttribute("x2", (p[0] + len * Math.cos(p[2])).toFixed(2));
    head.setAttribute("y2", (p[1] + len * Math.sin(p[2])).toFixed(2));
  }
  function sight(line, q, u) {  // the sight line from a target at q to a UAV at u
    line.setAttribute("x1", q[0]); line.setAttribute("y1", q[1]); line.setAttribute("x2", u[0]); line.setAttribute("y2", u[1]);
  }
  function cover(z, k) {  // a team's target z at slot k: its zone, filled while a UAV covers it, and the line to that UAV
    var q = byId[z.target].pose[k], by = z.covered[k] ? z.covered_by[k] : null, u = by === null ? null : byId[by].pose[k];
    var zone = $(z.target + "-zone"), line = $(z.target + "-sight");
    zone.setAttribute("visibility", q[0] === null ? "hidden" : "visible");
    if (q[0] !== null) zone.setAttribute("d", zonePath(q));
    zone.setAttribute("fill-opacity", z.covered[k] ? "0.22" : "0.05");
    zone.setAttribute("stroke-dasharray", z.covered[k] ? "none" : "4 3");
    var seen = q[0] !== null && u !== null && u[0] !== null;
    line.setAttribute("visibility", seen ? "visible" : "hidden");
    if (seen) { sight(line, q, u); line.setAttribute("stroke", byId[by].colour); }
  }
  function coverage(k) {  // a team's: whether each target is covered at slot k, and by which UAV
    return D.zones.map(function (z) {
      return z.label + ": " + (z.covered[k] === null ? "\u2013" : z.covered[k] ? "covered by " + byId[z.covered_by[k]].name : "not covered");
    }).join(", ");
  }

  function members(k) {  // a team's: every UAV's phase and role over the slot from t_k, and its replan reason
    return D.members.map(function (m) {
      return byId[m.uav].name + ": " + (m.phase[k] || "end") + (m.role[k] ? " (" + m.role[k] + ")" : "") +
        (m.replan[k] ? ", replan: " + m.replan[k] : "");
    }).join("; ");
  }

  var charts = [["kappa", "\u03ba disguise", ""], ["d", "d distance", " m"], ["nu", "\u03bd UAV speed", " m/s"],
                ["h", "UAV height above the target", " m"]];
  var CW = 400, CH = 130, PAD = 30;
  function chart(key) {
    var svg = $("chart-" + key), vals = D.metrics[key];
    svg.setAttribute("viewBox", "0 0 " + CW + " " + CH);
    svg.setAttribute("preserveAspectRatio", "none");
    var finite = vals.filter(function (v) { return v !== null; });
    var lo = Math.min.apply(null, finite.concat([0])), hi = Math.max.apply(null, finite.concat([1e-9]));
    var x = function (k) { return PAD + (CW - PAD - 6) * (K ? k / K : 0); };
    var y = function (v) { return CH - 16 - (CH - 26) * (v - lo) / (hi - lo || 1); };
    var pts = [];
    vals.forEach(function (v, k) { if (v !== null) pts.push(x(k).toFixed(1) + "," + y(v).toFixed(1)); });
    svg.innerHTML = "";
    var add = function (tag, attrs, text) { var e = el(tag, attrs, svg); if (text !== undefined) e.textContent = text; return e; };
    add("line", {x1: PAD, y1: CH - 16, x2: CW - 6, y2: CH - 16, stroke: "#999"});
    add("line", {x1: PAD, y1: 10, x2: PAD, y2: CH - 16, stroke: "#999"});
    add("text", {x: 2, y: 14, "font-size": 10, fill: "#555"}, hi.toFixed(1));
    add("text", {x: 2, y: CH - 16, "font-size": 10, fill: "#555"}, lo.toFixed(1));
    add("text", {x: CW - 6, y: CH - 3, "font-size": 10, fill: "#555", "text-anchor": "end"}, "slot " + K);
    add("polyline", {points: pts.join(" "), fill: "none", stroke: key === "nu" ? "@@UAV@@" : "#444", "stroke-width": 1.4});
    return {cursor: add("line", {x1: PAD, y1: 8, x2: PAD, y2: CH - 16, stroke: "@@TARGET@@", "stroke-width": 1.2}), x: x};
  }
  var cursors = {};
  charts.forEach(function (c) { cursors[c[0]] = chart(c[0]); });

  var slider = $("slider"), status = $("status");
  slider.max = String(K);
  function toHash(k) {  // the URL says which slot is shown (#t=K), without a hashchange event
    try { history.replaceState(null, "", "#t=" + k); } catch (e) { /* e.g. a sandboxed frame: the hash stays */ }
  }
  function fmt(v, unit) { return v === null || v === undefined ? "\u2013" : v.toFixed(2) + unit; }
  function show(k) {
    k = Math.max(0, Math.min(K, Math.round(k)));
    slider.value = String(k);
    var q = D.target[k], u = D.uav[k];
    D.vehicles.forEach(function (v) {
      place(v.id, v.pose[k]);
      $(v.id + "-trail").setAttribute("points", ptsOf(v.pose, k));
    });
    var branches = $("branches"), kept = D.branches[k] || [];
    branches.innerHTML = "";
    kept.forEach(function (b) {  // the zones the prediction in force expected for now, one per kept branch
      if (b[0] === null || b[1] === null || b[2] === null) return;
      var p = document.createElementNS(SVGNS, "path");
      p.setAttribute("d", zonePath(b));
      p.setAttribute("fill-opacity", (0.04 + 0.16 * b[3]).toFixed(3));
      p.setAttribute("stroke-opacity", (0.2 + 0.6 * b[3]).toFixed(3));
      p.setAttribute("stroke-width", (1 * scale).toFixed(2));
      branches.appendChild(p);
    });
    if (D.zones) D.zones.forEach(function (z) { cover(z, k); });
    else {
      $("zone").setAttribute("d", zonePath(q));
      $("zone").setAttribute("fill", D.in_zone[k] ? "@@ZONE@@" : "#ff7f0e");
      sight($("sight"), q, u);
    }
    charts.forEach(function (c) { var xx = cursors[c[0]].x(k).toFixed(1);
      cursors[c[0]].cursor.setAttribute("x1", xx); cursors[c[0]].cursor.setAttribute("x2", xx);
      $("label-" + c[0]).textContent = c[1] + ": " + fmt(D.metrics[c[0]][k], c[2]); });
    $("info").textContent = "t = " + D.time[k].toFixed(1) + " s, slot " + k + "/" + K + ", " + (D.members ?
      coverage(k) + "; " + members(k) : (D.phase[k] || "end") + ", " +
        (D.in_zone[k] ? "in zone" : "out of zone" + (D.out_cause[k] ? " (" + D.out_cause[k] + ")" : "")) +
        (D.replan[k] ? ", replan: " + D.replan[k] : ""));
    status.dataset.slot = String(k);
    status.dataset.branches = String(kept.length);
    status.dataset.target = q[0] + "," + q[1];
    status.dataset.uav = u[0] + "," + u[1];
    status.dataset.vehicles = D.vehicles.map(function (v) { return v.id + ":" + v.pose[k][0] + "," + v.pose[k][1]; }).join(" ");
    if (D.zones) status.dataset.coverage = D.zones.map(function (z) {  // target id: covering UAV's id, none or unknown
      return z.target + ":" + (z.covered[k] === null ? "unknown" : z.covered[k] ? z.covered_by[k] : "none"); }).join(" ");
  }
  var timer = null;
  function stop() { if (timer !== null) { clearInterval(timer); timer = null; } $("play").textContent = "Play"; }
  function play() {
    if (Number(slider.value) >= K) show(0);
    stop();
    $("play").textContent = "Pause";
    timer = setInterval(function () {
      var k = Number(slider.value) + 1;
      show(k);
      toHash(Math.min(k, K));
      if (k >= K) stop();
    }, 1000 * D.slot_s / Number($("speed").value));
  }
  $("play").addEventListener("click", function () { if (timer === null) play(); else stop(); });
  $("speed").addEventListener("change", function () { if (timer !== null) play(); });
  slider.addEventListener("input", function () { stop(); show(Number(slider.value)); toHash(slider.value); });
  function fromHash() {
    var h = location.hash.replace(/^#/, ""), params = {};
    h.split("&").forEach(function (kv) { var p = kv.split("="); if (p[0]) params[p[0]] = p.length > 1 ? p[1] : ""; });
    if (params.t !== undefined && !isNaN(Number(params.t))) { stop(); show(Number(params.t)); }
    if (params.play !== undefined) play();
  }
  window.addEventListener("hashchange", fromHash);
  setView(full);
  show(0);
  fromHash();
  status.dataset.ready = "1";
  window.__replayReport();
})();
