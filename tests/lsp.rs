//! `shoal lsp` driven over JSON-RPC (an in-memory connection, the messages
//! an editor sends): diagnostics with the compiler's codes and help, hover
//! with types and docs (the stdlib's included), go to definition across an
//! import, completion of stdlib names, block fields and units.

use lsp_server::{Connection, Message, Notification, Request, RequestId};
use serde_json::{Value, json};
use std::time::Duration;

struct Client {
    conn: Connection,
    next: i32,
    server: Option<std::thread::JoinHandle<Result<(), String>>>,
}

impl Client {
    fn start() -> Client {
        let (server, conn) = Connection::memory();
        let handle = std::thread::spawn(move || shoal::lsp::serve(&server));
        let mut c = Client {
            conn,
            next: 1,
            server: Some(handle),
        };
        let caps = c.request("initialize", json!({ "capabilities": {} }));
        assert_eq!(caps["capabilities"]["hoverProvider"], true);
        c.notify("initialized", json!({}));
        c
    }

    fn notify(&self, method: &str, params: Value) {
        self.conn
            .sender
            .send(Message::Notification(Notification::new(
                method.into(),
                params,
            )))
            .unwrap();
    }

    fn recv(&self) -> Message {
        self.conn
            .receiver
            .recv_timeout(Duration::from_secs(60))
            .expect("the server answers")
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = RequestId::from(self.next);
        self.next += 1;
        self.conn
            .sender
            .send(Message::Request(Request::new(
                id.clone(),
                method.into(),
                params,
            )))
            .unwrap();
        loop {
            if let Message::Response(r) = self.recv() {
                assert_eq!(r.id, id);
                return r.response_result.expect("an answer, not an error");
            }
        }
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&self, uri: &str) -> Vec<Value> {
        loop {
            if let Message::Notification(n) = self.recv()
                && n.method == "textDocument/publishDiagnostics"
                && n.params["uri"] == uri
            {
                return n.params["diagnostics"].as_array().unwrap().clone();
            }
        }
    }

    fn at(&mut self, method: &str, uri: &str, line: u32, character: u32) -> Value {
        self.request(
            method,
            json!({
                "textDocument": { "uri": uri },
                "position": { "line": line, "character": character },
            }),
        )
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        self.server.take().unwrap().join().unwrap().unwrap();
    }
}

/// Line and UTF-16 column of the first `needle` in `text`, plus `shift`
/// characters.
fn pos(text: &str, needle: &str, shift: u32) -> (u32, u32) {
    let at = text.find(needle).unwrap_or_else(|| panic!("{needle}"));
    let line = text[..at].matches('\n').count() as u32;
    let start = text[..at].rfind('\n').map_or(0, |p| p + 1);
    let col: usize = text[start..at].chars().map(char::len_utf16).sum();
    (line, col as u32 + shift)
}

const SCENE: &str = "import std.water
import \"iops.shoal\" as iops

/// How deep the floor is.
param floor = 12 m

bands 440 nm .. 560 nm step 60 nm
sun { zenith = 30 m  irradiance = std.solar.extraterrestrial }
medium m { base = water.slab(a = 0.1 /m, b = iops.b_particles) }
bottom { depth = floor  reflectance = 0.2 }
sensor c = camera {
    position = (0 m, 0 m, 10 m)
    look_at = (0 m, 0 m, 0 m)
    up = (0, 1, 0)
    fov = 10 deg
    resolution = 8 x 8

}
";

const IOPS: &str =
    "//! Particles of the test.\n\n/// Scattering by the particles.\nlet b_particles = 0.3 /m\n";

#[test]
fn an_editor_gets_diagnostics_hover_definitions_and_completion() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("scene.shoal");
    std::fs::write(&scene_path, SCENE).unwrap();
    std::fs::write(dir.path().join("iops.shoal"), IOPS).unwrap();
    let uri = shoal::lsp::path_to_uri(&scene_path);
    let iops_uri = shoal::lsp::path_to_uri(&dir.path().join("iops.shoal"));

    let mut c = Client::start();
    c.notify(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri, "languageId": "shoal", "version": 1, "text": SCENE } }),
    );

    // The compiler's own diagnostic, where `shoal check` puts it.
    let diags = c.diagnostics(&uri);
    assert_eq!(diags.len(), 1, "{diags:#?}");
    let d = &diags[0];
    assert_eq!(d["code"], "shoal::unit::mismatch");
    assert_eq!(d["severity"], 1);
    let (line, col) = pos(SCENE, "30 m", 0);
    assert_eq!(
        d["range"]["start"],
        json!({ "line": line, "character": col })
    );
    assert!(d["message"].as_str().unwrap().contains("zenith"));

    // Fixed in the editor: the diagnostics clear.
    let fixed = SCENE.replace("zenith = 30 m", "zenith = 30 deg");
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 2 }, "contentChanges": [{ "text": fixed }] }),
    );
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());

    let hover = |c: &mut Client, needle: &str, shift: u32| {
        let (l, ch) = pos(&fixed, needle, shift);
        c.at("textDocument/hover", &uri, l, ch)["contents"]["value"]
            .as_str()
            .unwrap_or("")
            .to_string()
    };
    // A param: its line, its type (evaluated), its doc comment.
    let h = hover(&mut c, "= floor", 3);
    assert!(
        h.contains("param floor = 12 m") && h.contains("a quantity in m"),
        "{h}"
    );
    assert!(h.contains("How deep the floor is."), "{h}");
    // A stdlib name: its doc from the stdlib source and its type.
    let h = hover(&mut c, "std.solar.extraterrestrial", 12);
    assert!(
        h.contains("extraterrestrial") && h.contains("Thuillier"),
        "{h}"
    );
    // A name from an imported file.
    let h = hover(&mut c, "iops.b_particles", 7);
    assert!(
        h.contains("Scattering by the particles.") && h.contains("1/m"),
        "{h}"
    );
    // A block field: meaning, kind and range from the schema.
    let h = hover(&mut c, "zenith", 1);
    assert!(
        h.contains("the sun's zenith angle") && h.contains("[0°, 180°]"),
        "{h}"
    );
    // A builtin.
    let h = hover(&mut c, "slab(", 1);
    assert!(h.contains("slab("), "{h}");

    // Go to definition: in the file, and across the import.
    let (l, ch) = pos(&fixed, "= floor", 3);
    let def = c.at("textDocument/definition", &uri, l, ch);
    assert_eq!(def["uri"], uri);
    assert_eq!(def["range"]["start"], json!({ "line": 4, "character": 6 }));
    let (l, ch) = pos(&fixed, "iops.b_particles", 7);
    let def = c.at("textDocument/definition", &uri, l, ch);
    assert_eq!(def["uri"], iops_uri);
    assert_eq!(def["range"]["start"], json!({ "line": 3, "character": 4 }));

    let labels = |v: Value| -> Vec<String> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|i| i["label"].as_str().unwrap().to_string())
            .collect()
    };
    // Completion after `water.`: the module's names.
    let typing = fixed.replace("base = water.slab(", "base = water.");
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 3 }, "contentChanges": [{ "text": typing }] }),
    );
    c.diagnostics(&uri);
    let (l, ch) = pos(&typing, "water.", 6);
    let got = labels(c.at("textDocument/completion", &uri, l, ch));
    assert!(
        got.contains(&"sea".to_string()) && got.contains(&"pure".to_string()),
        "{got:?}"
    );
    // At the start of a field in a camera: its fields.
    let (l, ch) = pos(&typing, "\n\n}", 1);
    let got = labels(c.at("textDocument/completion", &uri, l + 1, 0));
    for f in ["position", "look_at", "fov", "up", "detector"] {
        assert!(
            got.contains(&f.to_string()),
            "{f} not in {got:?} at {l}:{ch}"
        );
    }
    // After a number: units.
    let (l, ch) = pos(&typing, "10 deg", 3);
    let got = labels(c.at("textDocument/completion", &uri, l, ch));
    assert!(
        got.contains(&"deg".to_string()) && got.contains(&"nm".to_string()),
        "{got:?}"
    );
    // After `std.`: the library's modules.
    let typing = typing.replace("std.solar.extraterrestrial", "std.");
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 4 }, "contentChanges": [{ "text": typing }] }),
    );
    c.diagnostics(&uri);
    let (l, ch) = pos(&typing, "std. }", 4);
    let got = labels(c.at("textDocument/completion", &uri, l, ch));
    assert!(
        got.contains(&"water".to_string()) && got.contains(&"solar".to_string()),
        "{got:?}"
    );

    // Formatting: one edit with `shoal fmt`'s text, none when formatted.
    let messy = "sun {\nzenith=30 deg\n}\n";
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 5 }, "contentChanges": [{ "text": messy }] }),
    );
    c.diagnostics(&uri);
    let fmt = json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } });
    let edits = c.request("textDocument/formatting", fmt.clone());
    let formatted = "sun {\n    zenith = 30 deg\n}\n";
    assert_eq!(edits[0]["newText"], formatted);
    assert_eq!(
        edits[0]["range"]["end"],
        json!({ "line": 3, "character": 0 })
    );
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 6 }, "contentChanges": [{ "text": formatted }] }),
    );
    c.diagnostics(&uri);
    assert_eq!(c.request("textDocument/formatting", fmt), json!([]));

    c.notify(
        "textDocument/didClose",
        json!({ "textDocument": { "uri": uri } }),
    );
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());
    c.stop();
}

/// A request the server does not answer is an error response, not a
/// crash; the server keeps serving.
#[test]
fn an_unknown_request_is_an_error_and_the_server_goes_on() {
    let mut c = Client::start();
    let id = RequestId::from(99);
    c.conn
        .sender
        .send(Message::Request(Request::new(
            id.clone(),
            "textDocument/rename".into(),
            json!({}),
        )))
        .unwrap();
    match c.recv() {
        Message::Response(r) => {
            assert_eq!(r.id, id);
            assert_eq!(r.response_result.unwrap_err().code, -32601);
        }
        other => panic!("{other:?}"),
    }
    // A hover on a document never opened: null.
    let v = c.at("textDocument/hover", "file:///nowhere.shoal", 0, 0);
    assert_eq!(v, Value::Null);
    c.stop();
}
