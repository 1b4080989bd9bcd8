window.__replayErrors = [];
window.__replayReport = function (message) {
  if (message !== undefined) window.__replayErrors.push(String(message));
  var s = document.getElementById("status");
  if (s) { s.dataset.errors = String(window.__replayErrors.length); s.textContent = window.__replayErrors.join("\n"); }
};
window.addEventListener("error", function (e) { window.__replayReport(e.message || e); });
window.addEventListener("unhandledrejection", function (e) { window.__replayReport("rejection: " + e.reason); });
(function () { var orig = console.error; console.error = function () {
  window.__replayReport(Array.prototype.join.call(arguments, " ")); return orig.apply(console, arguments); }; })();
