//! `POST /api/drive`: the operator's page drives the robot
//! (`walkertrack drive manual --serve`): the body is one
//! `experiment::drive::DriveCommand`, `{"forward_m_s": 0.05,
//! "turn_rad_s": 0.0}`, handed to the drive loop as it comes, under the
//! token like every other route. The page holding a key repeats its
//! command (every 0.2 s); the loop bounds each command (speed, turn rate,
//! wheel limits, arena) and lets it lapse after its watchdog's 0.5 s, so a
//! page that goes quiet stops the robot. `GET /drive` is that page (no
//! token to load it: it asks for one, as the station's page does).
//!
//! A run that takes no drive commands (a tracking run) answers 404; a
//! drive that has ended answers 409.

use std::sync::mpsc::Sender;
use std::sync::Mutex;

use experiment::drive::DriveCommand;

use crate::http::Response;

/// The drive page: arrow keys or WASD and its buttons, space or the stop
/// button to stop, each held command repeated every 0.2 s.
pub const PAGE: &str = r#"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>walkertrack drive</title>
<style>body{font-family:sans-serif;text-align:center}button{width:5em;height:3em;margin:.2em;font-size:1.2em}</style></head>
<body><h1>walkertrack drive</h1>
<p id="state">hold an arrow key, WASD or a button; space stops; let go and the robot stops</p>
<div><button data-k="up">&#9650;</button></div>
<div><button data-k="left">&#9664;</button><button data-k="stop">&#9632;</button><button data-k="right">&#9654;</button></div>
<div><button data-k="down">&#9660;</button></div>
<p><label>speed, m/s <input id="v" type="number" value="0.05" step="0.01" min="0"></label>
<label>turn, rad/s <input id="w" type="number" value="0.3" step="0.05" min="0"></label></p>
<script>
"use strict";
const token = (location.hash.match(/token=([^&]+)/) || [])[1] || prompt("the station's token");
const state = document.getElementById("state");
let held = null;
function command(k) {
  const v = +document.getElementById("v").value, w = +document.getElementById("w").value;
  return {up: [v, 0], down: [-v, 0], left: [0, w], right: [0, -w], stop: [0, 0]}[k];
}
async function send(k) {
  const [f, t] = command(k);
  try {
    const r = await fetch("/api/drive", {method: "POST",
      headers: {"Authorization": "Bearer " + token, "Content-Type": "application/json"},
      body: JSON.stringify({forward_m_s: f, turn_rad_s: t})});
    const j = await r.json();
    state.textContent = r.ok ? k + ": " + f + " m/s, " + t + " rad/s" : "refused: " + j.error;
  } catch (e) { state.textContent = "no answer: " + e; }
}
function press(k) { if (k === "stop") { held = null; send("stop"); } else if (held !== k) { held = k; send(k); } }
function release(k) { if (held === k) { held = null; send("stop"); } }
setInterval(() => { if (held) send(held); }, 200);
const keys = {ArrowUp: "up", w: "up", ArrowDown: "down", s: "down", ArrowLeft: "left", a: "left",
  ArrowRight: "right", d: "right", " ": "stop"};
addEventListener("keydown", e => { const k = keys[e.key]; if (k) { e.preventDefault(); press(k); } });
addEventListener("keyup", e => { const k = keys[e.key]; if (k) release(k); });
addEventListener("blur", () => { if (held) release(held); });
for (const b of document.querySelectorAll("button")) {
  const k = b.dataset.k;
  b.addEventListener("pointerdown", () => press(k));
  b.addEventListener("pointerup", () => release(k));
  b.addEventListener("pointerleave", () => release(k));
}
</script></body></html>
"#;

/// Where the page's drive commands go: the drive loop's channel.
#[derive(Debug)]
pub struct DriveInput {
    sender: Mutex<Sender<DriveCommand>>,
}

impl DriveInput {
    /// Commands go to `sender` (the other end: the drive loop's
    /// `ManualInput`).
    pub fn new(sender: Sender<DriveCommand>) -> Self {
        Self {
            sender: Mutex::new(sender),
        }
    }
}

/// `method /drive`: the page, self-contained as the robot's own.
pub fn page(method: &str) -> Response {
    crate::server::page_response(method, PAGE)
}

/// The answer to `method /api/drive` with `body`, handing a good command
/// to `input`.
pub fn route(method: &str, body: &[u8], input: Option<&DriveInput>) -> Response {
    if method != "POST" {
        return Response::error(405, "/api/drive is a command: POST it").with("Allow", "POST");
    }
    let Some(input) = input else {
        return Response::error(
            404,
            "this run takes no drive commands (`walkertrack drive manual --serve` does)",
        );
    };
    let command = match command_of(body) {
        Ok(command) => command,
        Err(message) => return Response::error(400, &message),
    };
    let sent = match input.sender.lock() {
        Ok(sender) => sender.send(command).is_ok(),
        Err(_) => false,
    };
    if !sent {
        return Response::error(409, "the drive has ended");
    }
    Response::json(
        200,
        &serde_json::json!({
            "command": "drive",
            "forward_m_s": command.forward_m_s,
            "turn_rad_s": command.turn_rad_s,
            "message": "sent; it holds for the drive's watchdog (0.5 s): repeat it to keep driving",
        }),
    )
}

/// The command in `body`, or why it is refused.
fn command_of(body: &[u8]) -> Result<DriveCommand, String> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Err("/api/drive needs a body: {\"forward_m_s\": M_PER_S, \"turn_rad_s\": RAD_PER_S}".into());
    }
    let command: DriveCommand =
        serde_json::from_slice(body).map_err(|e| format!("the body of /api/drive: {e}"))?;
    command
        .validate()
        .map_err(|message| format!("the body of /api/drive: {message}"))?;
    Ok(command)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bodies_are_checked_and_good_commands_sent() {
        let (send, receive) = std::sync::mpsc::channel();
        let input = DriveInput::new(send);
        let ok = route(
            "POST",
            br#"{"forward_m_s": 0.05, "turn_rad_s": -0.2}"#,
            Some(&input),
        );
        assert_eq!(ok.status, 200);
        assert_eq!(
            receive.try_recv(),
            Ok(DriveCommand {
                forward_m_s: 0.05,
                turn_rad_s: -0.2
            })
        );
        for (body, what) in [
            (&b""[..], "needs a body"),
            (br#"{"forward_m_s": 0.05}"#, "missing field"),
            (
                br#"{"forward_m_s": 0.05, "turn_rad_s": 0, "x": 1}"#,
                "unknown field",
            ),
            (br#"{"forward_m_s": "fast", "turn_rad_s": 0}"#, "invalid type"),
        ] {
            let refused = route("POST", body, Some(&input));
            assert_eq!(refused.status, 400);
            assert!(String::from_utf8_lossy(&refused.body).contains(what), "{what}");
        }
        assert_eq!(route("GET", b"", Some(&input)).status, 405);
        assert_eq!(
            route("POST", br#"{"forward_m_s": 0, "turn_rad_s": 0}"#, None).status,
            404
        );
        drop(receive);
        let ended = route("POST", br#"{"forward_m_s": 0, "turn_rad_s": 0}"#, Some(&input));
        assert_eq!(ended.status, 409);
    }
}
