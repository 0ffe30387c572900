window.addEventListener("load", function () {
  var block = document.querySelector("details.imap");
  block.open = true;
  var tries = 0;
  function wait() {
    tries += 1;
    if (block.getAttribute("data-drawn") !== "true") { if (tries < 400) { setTimeout(wait, 50); } return; }
    var plot = block.querySelector(".imap-plot");
    var drag = plot.querySelector(".nsewdrag");
    var box = drag.getBoundingClientRect();
    var xa = plot._fullLayout.xaxis, ya = plot._fullLayout.yaxis;
    var x = box.left + xa.l2p(IX), y = box.top + ya.l2p(IY);
    var opts = {clientX: x, clientY: y, bubbles: true, cancelable: true, view: window};
    drag.dispatchEvent(new MouseEvent("mousemove", opts));
    setTimeout(function () {
      drag.dispatchEvent(new MouseEvent("mousemove", opts));
      drag.dispatchEvent(new MouseEvent("mousedown", Object.assign({buttons: 1, button: 0}, opts)));
      document.dispatchEvent(new MouseEvent("mouseup", Object.assign({button: 0}, opts)));
      setTimeout(function () {
        document.body.setAttribute("data-test-hovered", block.getAttribute("data-hovered-run") || "");
        document.body.setAttribute("data-test-clicked", block.getAttribute("data-clicked-run") || "");
        document.body.setAttribute("data-test-hash", window.location.hash);
      }, 300);
    }, 300);
  }
  wait();
});
