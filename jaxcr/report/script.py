"""The report page's own script: the outcome map's click handler and the 3-D plan view
with its step slider and play button, plain JS on the plotly.js the page embeds.

It reads the plans' JSON (``data.plan``) on the first click, builds the target's meshes
from their profiles (surfaces of revolution in target coordinates), places them at each
step's target frame and redraws the plan with ``Plotly.react`` (the camera is kept while
stepping: ``uirevision``). The page's tests drive it in a real browser
(tests/test_report.py).
"""

from __future__ import annotations

import json

#: One colour per robot segment, base to tip (Okabe-Ito, not the outcome colours' order).
SEGMENT_COLOURS = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00")

#: The page's script: the outcome map's click handler and the 3-D plan view with its step
#: slider and play button (plain JS on the plotly.js the page embeds).
SCRIPT = r"""
"use strict";
var JaxcrReport = (function () {
  var SEGMENT_COLOURS = SEGMENT_COLOURS_JSON;
  var plans = null, plan = null, step = 0, timer = null;

  function allPlans() {  // the embedded JSON, parsed on first use
    if (plans === null) plans = JSON.parse(document.getElementById("plans").textContent);
    return plans;
  }
  function el(id) { return document.getElementById(id); }

  function place(mesh, f) {  // target coordinates -> world: c + u e_u + v e_v + a n
    var x = [], y = [], z = [];
    for (var p = 0; p < mesh.u.length; p++) {
      var u = mesh.u[p], v = mesh.v[p], a = mesh.a[p];
      x.push(f[0] + u * f[3] + v * f[6] + a * f[9]);
      y.push(f[1] + u * f[4] + v * f[7] + a * f[10]);
      z.push(f[2] + u * f[5] + v * f[8] + a * f[11]);
    }
    return {x: x, y: y, z: z};
  }
  function revolve(profile, n) {  // a closed surface of revolution (data.revolution_mesh)
    var m = {u: [], v: [], a: [], i: [], j: [], k: []};
    profile.rho.forEach(function (r, p) {
      for (var t = 0; t < n; t++) {
        m.u.push(r * Math.cos(2 * Math.PI * t / n));
        m.v.push(r * Math.sin(2 * Math.PI * t / n));
        m.a.push(profile.a[p]);
        if (p > 0) {  // two triangles between this circle and the one before
          var i0 = (p - 1) * n + t, i1 = (p - 1) * n + (t + 1) % n;
          m.i.push(i0, i1); m.j.push(i1, i1 + n); m.k.push(i0 + n, i0 + n);
        }
      }
    });
    return m;
  }
  function column(points, i) { return points.map(function (p) { return p[i]; }); }

  function traces(k) {  // everything drawn at step index k
    var t = plan.target, f = t.frames[Math.min(k, t.frames.length - 1)];
    var out = [];
    [["expanded", "expanded target (r_tar + r_CR)", "#9a9a9a", 0.18],
     ["solid", "target", "#4d4d4d", 0.55]].forEach(function (m) {
      var mesh = plan.meshes[m[0]], xyz = place(mesh, f);
      out.push({type: "mesh3d", name: m[1], x: xyz.x, y: xyz.y, z: xyz.z,
                i: mesh.i, j: mesh.j, k: mesh.k, color: m[2], opacity: m[3],
                flatshading: true, hoverinfo: "skip", showlegend: true});
    });
    var h = 0.6 * t.length;
    out.push({type: "scatter3d", mode: "lines", name: "target axis",
              x: [f[0] - h * f[9], f[0] + h * f[9]], y: [f[1] - h * f[10], f[1] + h * f[10]],
              z: [f[2] - h * f[11], f[2] + h * f[11]], line: {color: "#D55E00", width: 4},
              hoverinfo: "skip"});
    out.push({type: "scatter3d", mode: "lines", name: "C0 (start)",
              x: column(plan.c0, 0), y: column(plan.c0, 1), z: column(plan.c0, 2),
              line: {color: "#999999", width: 3, dash: "dash"}, hoverinfo: "skip"});
    var ends = plan.backbone.slice(0, k + 1).map(function (b) { return b[b.length - 1]; });
    out.push({type: "scatter3d", mode: "lines", name: "end point P_E so far",
              x: column(ends, 0), y: column(ends, 1), z: column(ends, 2),
              line: {color: "#000000", width: 2}, hoverinfo: "skip"});
    var pts = plan.backbone[k];
    plan.segments.forEach(function (s, j) {
      var seg = pts.slice(s[0], s[1]);
      out.push({type: "scatter3d", mode: "lines+markers", name: "segment " + (j + 1),
                x: column(seg, 0), y: column(seg, 1), z: column(seg, 2),
                line: {color: SEGMENT_COLOURS[j % SEGMENT_COLOURS.length], width: 7},
                marker: {size: 3, color: "#222222"}, hoverinfo: "skip"});
    });
    return out;
  }

  function layout() {
    var r = plan.ranges, ax = function (name, range) {
      return {title: {text: name + " (m)"}, range: range, autorange: false};
    };
    return {title: {text: "round " + plan.round + " (" + plan.variant + "): " +
                          plan.final_status + " after " + plan.steps[plan.steps.length - 1] +
                          " steps; outcome " + plan.outcome},
            uirevision: plan.variant + "/" + plan.round, height: 620,
            margin: {l: 0, r: 0, t: 50, b: 0}, legend: {x: 0, y: 1},
            scene: {xaxis: ax("x", r.x), yaxis: ax("y", r.y), zaxis: ax("z", r.z),
                    aspectmode: "manual", aspectratio: r.aspect}};
  }

  function label(k) {
    var fmt = function (a, d) { return a.length && a[k] !== null ? a[k].toFixed(d) : "-"; };
    return "step " + plan.steps[k] + " of " + plan.steps[plan.steps.length - 1] +
           " | " + plan.status[k] + " | gap " + fmt(plan.gap, 4) + " m | clearance " +
           fmt(plan.clearance, 4) + " m | t " + fmt(plan.time, 2) + " s";
  }

  function setStep(k) {  // draw step index k of the shown plan
    if (plan === null) return;
    step = Math.max(0, Math.min(plan.steps.length - 1, Number(k)));
    el("plan-step").value = step;
    el("plan-step-label").textContent = label(step);
    var div = el("plan");
    div.dataset.step = String(plan.steps[step]);
    Plotly.react(div, traces(step), layout(), {responsive: true});
  }

  function stop() {
    if (timer !== null) clearInterval(timer);
    timer = null;
    el("plan-play").textContent = "\u25B6 play";
  }
  function play() {  // play from the shown step (from the start when at the end)
    if (plan === null) return;
    if (timer !== null) { stop(); return; }
    if (step >= plan.steps.length - 1) setStep(0);
    el("plan-play").textContent = "\u23F8 pause";
    timer = setInterval(function () {
      if (step >= plan.steps.length - 1) { stop(); return; }
      setStep(step + 1);
    }, 120);
  }

  function message(text) {
    el("plan-message").textContent = text;
  }

  function show(variant, round) {  // open the 3-D plan of one round below the map
    stop();
    el("plan-box").hidden = false;
    var byVariant = allPlans().plans[variant] || {};
    var found = byVariant[String(round)];
    var div = el("plan");
    div.dataset.variant = variant;
    div.dataset.round = String(round);
    if (!found) {
      plan = null;
      el("plan-controls").hidden = true;
      div.hidden = true;
      div.dataset.steps = "0";
      var left = (allPlans().left_out[variant] || []).indexOf(round) >= 0;
      message(left ? "the plan of round " + round + " (" + variant + ") was left out of " +
                     "this page: " + allPlans().limit_note
                   : "no trajectory recorded for round " + round + "; add it to " +
                     "trajectories.rounds (variant " + variant + ") and run again");
      return;
    }
    plan = found;
    plan.meshes = plan.meshes || {solid: revolve(plan.target.solid, plan.target.n_theta),
                                  expanded: revolve(plan.target.expanded, plan.target.n_theta)};
    message("round " + round + " of " + variant + ": " + plan.steps.length +
            " recorded configurations" + (plan.target.moving ?
            "; the moving target is drawn where it is at each step" : ""));
    el("plan-controls").hidden = false;
    div.hidden = false;
    div.dataset.steps = String(plan.steps.length);
    var slider = el("plan-step");
    slider.max = plan.steps.length - 1;
    setStep(0);
    el("plan-box").scrollIntoView({block: "nearest"});
  }

  function attach(id) {  // called once the outcome map is drawn
    var map = el(id);
    map.on("plotly_click", function (ev) {
      if (ev.points && ev.points.length) {
        var c = ev.points[0].customdata;
        show(c[0], Number(c[1]));
      }
    });
    whenParsed(function () {  // the plan's controls come after the map in the page
      el("plan-step").addEventListener("input", function (ev) {
        stop();
        setStep(ev.target.value);
      });
      el("plan-play").addEventListener("click", play);
      map.dataset.ready = "1";
    });
  }
  function whenParsed(f) {
    if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", f);
    else f();
  }

  return {attach: attach, show: show, setStep: setStep, play: play, stop: stop};
})();
"""



def script() -> str:
    """``SCRIPT`` with the segment colours filled in."""
    return SCRIPT.replace("SEGMENT_COLOURS_JSON", json.dumps(list(SEGMENT_COLOURS)))
