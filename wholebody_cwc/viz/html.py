"""The offline HTML page of a Meshcat scene: the seek-and-load script.

Injected into Meshcat's static page: ``page.html?t=1.5`` seeks to 1.5 s and pauses; the page
holds its ``load`` event until the scene is drawn.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    pass



#: Line that meshcat 0.3.2's static HTML uses to create the viewer; the seek script goes after it.
VIEWER_LINE = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'
COMMAND_MARK = 'fetch("data:application/octet-binary;base64,'

def seek_script(
    n_commands: int,
    camera_target: list[float] | None = None,
    legend: list[tuple[int | None, str]] | None = None,
) -> str:
    """JavaScript injected after the viewer creation in the static page.

    It makes the embedded meshcat commands run in document order (meshcat's page runs each one
    when its data-URL fetch resolves, in any order) and counts them. The animation is loaded
    only once all are handled (so that it starts at 0 s with the meshes in place, and no static
    transform overrides it); then it is seeked to ``?t=`` seconds and paused, or played. It holds
    the page's ``load`` event (an open, never closed ``document.open()`` in a hidden iframe)
    until the scene has been rendered for a few frames, or 120 s at most (two robots' meshes
    load slowly on a busy machine). ``camera_target`` (three.js y-up coordinates) becomes the
    orbit center. ``legend`` lines ``(0xRRGGBB or None,
    text)`` are shown in the lower left corner.

    Just before the load event is released (after the seek, before the last frames are drawn)
    the page dispatches a ``wbc-ready`` event on ``window`` (``event.detail.seek``: the ``?t=``
    value or NaN): a listener may inspect the three.js scene (``viewer.scene``), seek with
    ``wbcSeek(t)`` (it must seek back), and its DOM changes are in ``chromium --dump-dom``.
    """
    return """
(function () {
  var total = %d, handled = 0, released = false, cameraTarget = %s, legend = %s;
  var query = new URLSearchParams(window.location.search);
  var seek = query.has("t") ? parseFloat(query.get("t")) : NaN;
  window.wbcStatus = "loading";
  var hold = document.createElement("iframe");
  hold.style.display = "none";
  document.body.appendChild(hold);
  var holdDoc = hold.contentDocument;
  holdDoc.open();
  holdDoc.write("<p>waiting for the scene</p>");
  function release(status) {
    if (released) { return; }
    released = true;
    window.wbcStatus = status;
    document.documentElement.setAttribute("data-wbc-status", status);
    holdDoc.close();
  }
  setTimeout(function () { release("timeout"); }, 120000);
  function afterFrames(n, callback) {
    if (n <= 0) { callback(); return; }
    requestAnimationFrame(function () { afterFrames(n - 1, callback); });
  }
  function ready() {
    if (cameraTarget !== null) {
      viewer.controls.target.set(cameraTarget[0], cameraTarget[1], cameraTarget[2]);
      viewer.controls.update();
    }
    var animator = viewer.animator;
    if (pendingAnimation !== null) {
      var options = pendingAnimation[1];
      var play = options.play === undefined ? true : options.play;
      options.play = true;  // actions must be running to be seeked
      setAnimation(pendingAnimation[0], options);
      if (!isNaN(seek)) {
        animator.pause();
        var t = Math.max(0, Math.min(animator.duration, seek));
        animator.seek(t);
        animator.display_progress(t);
      } else if (!play) {
        animator.pause();
        animator.reset();
      }
    }
    showLegend();
    try {
      window.dispatchEvent(new CustomEvent("wbc-ready", { detail: { seek: seek } }));
    } catch (err) { console.error("wbc-ready listener", err); }
    viewer.set_dirty();
    afterFrames(3, function () { release(isNaN(seek) ? "playing" : "seeked"); });
  }
  function showLegend() {
    if (!legend.length) { return; }
    var box = document.createElement("div");
    box.id = "wbc-legend";
    box.style.cssText = "position:absolute;left:10px;bottom:10px;padding:6px 10px;" +
      "background:rgba(255,255,255,0.85);border-radius:4px;font:13px/1.45 sans-serif;" +
      "color:#111;pointer-events:none;";
    legend.forEach(function (entry) {
      var line = document.createElement("div");
      if (entry[0] !== null) {
        var swatch = document.createElement("span");
        swatch.style.cssText = "display:inline-block;width:12px;height:12px;margin-right:6px;" +
          "vertical-align:-1px;border-radius:2px;background:#" +
          ("000000" + entry[0].toString(16)).slice(-6) + ";";
        line.appendChild(swatch);
      }
      line.appendChild(document.createTextNode(entry[1]));
      box.appendChild(line);
    });
    document.body.appendChild(box);
  }
  window.wbcSeek = function (t) {
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
  };
  // meshcat's page fetches every command (a data: URL) and handles it when its fetch resolves,
  // in no fixed order, so the scene (and its draw order, visible where surfaces coincide)
  // could differ between loads. The fetches hand their bytes over in document order instead.
  var gates = [], issued = 0;
  function gate(k) {
    if (!gates[k]) {
      var g = {};
      g.promise = new Promise(function (resolve) { g.open = resolve; });
      gates[k] = g;
    }
    return gates[k];
  }
  function oneDone() {
    handled += 1;
    gate(handled).open();
    if (handled === total) { ready(); }
  }
  gate(0).open();
  var realFetch = window.fetch.bind(window);
  window.fetch = function (url) {
    if (issued < total && typeof url === "string" &&
        url.lastIndexOf("data:application/octet-binary;base64,", 0) === 0) {
      var k = issued++;
      var bytes = realFetch(url).then(function (res) { return res.arrayBuffer(); });
      var ordered = gate(k).promise.then(function () { return bytes; });
      ordered.catch(function (err) { console.error("meshcat command", k, err); oneDone(); });
      return Promise.resolve({ arrayBuffer: function () { return ordered; } });
    }
    return realFetch.apply(window, arguments);
  };
  // The animation is loaded only once every static transform has been applied: three.js's mixer
  // writes a property only when its value differs from the last one it wrote (or, at start,
  // from the object's state), so a later set_transform would otherwise stick.
  var pendingAnimation = null;
  var setAnimation = viewer.set_animation.bind(viewer);
  viewer.set_animation = function (animations, options) {
    if (handled < total) { pendingAnimation = [animations, options || {}]; return; }
    setAnimation(animations, options);
  };
  var handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    try { handle(bytes); } finally { oneDone(); }
  };
  if (total === 0) { requestAnimationFrame(ready); }
})();
""" % (n_commands, json.dumps(camera_target), json.dumps(legend or []))  # noqa: UP031



