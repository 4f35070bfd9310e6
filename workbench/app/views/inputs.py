"""Number boxes that keep the minus sign of a negative decimal while it is typed.

viser's number boxes (the one beside every slider, and ``add_number``) are
controlled inputs: each keystroke that parses to a finite number is sent to
the server and written back into the box. Typing −0.5 passes through "-0",
which parses to −0 and is written back as "0", so the minus sign is gone
before the "." and "5" arrive: the box ends at 0.5 (ω0 = 3.16 instead of
0.316 rad/s). −1 is unaffected, as "-1" is not zero.

The page therefore gets one small script (viser's own ``RunJavascriptMessage``,
the message it uses to load plotly.js): a capture-phase ``input`` listener that
holds back the partial texts equal to zero but written with a minus sign
("-0", "-0.", "-0.0", "-.0"), so the box keeps what the user typed and the
first keystroke that makes it non-zero ("-0.5") goes through as usual. An
intentional −0 needs no minus sign, so nothing else changes.
"""

from __future__ import annotations

from viser import _messages

#: Holds back, before the page's own handlers see it, an edit that leaves "minus zero" in a text box.
KEEP_MINUS_JS = r"""
(() => {
  if (window.__workbenchKeepsMinus) return;
  window.__workbenchKeepsMinus = true;
  window.addEventListener('input', (event) => {
    const box = event.target;
    if (!(box instanceof HTMLInputElement) || box.type !== 'text') return;
    const text = box.value.trim();
    if (/^-0*\.?0*$/.test(text) && /0/.test(text)) event.stopImmediatePropagation();
  }, true);
})();
"""


def run_script(client, source: str) -> None:
    """Run ``source`` (the project's own script, never user text) in ``client``'s page."""
    client.gui._websock_interface.queue_message(_messages.RunJavascriptMessage(source=source))


def keep_minus_sign(client) -> None:
    """Send the script to ``client``'s page (once per page; a second copy does nothing)."""
    run_script(client, KEEP_MINUS_JS)
