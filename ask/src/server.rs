//! The tool: the live [`Machine`], its journal, the answered queries, and the routes.
//!
//! Routes: `GET /` (the page), `GET /app.js`, `GET /app.css`, `GET /api/state` (settings,
//! road, open query, posterior), `POST /api/answer` (`{"query": id, "answers": [codes]}`),
//! `GET /export` (weights and all evidence). Requests are handled one at a time in arrival
//! order, so answers are applied in order and a repeat of an applied answer is seen as one.

use crate::http::{read_request, write_response, Request, Response, TIMEOUT};
use crate::journal::{answers_of, ask_name, entry_line, header, Entry, Journal};
use crate::session::{Estimate, Machine, Query, Settings};
use consim_core::reward::Answer;
use serde_json::{json, Value};
use std::net::TcpListener;
use std::path::Path;

/// Sample spacing of the drawn road paths (m).
const ROAD_STEP: f32 = 1.0;
/// Most points of one drawn road path.
const MAX_ROAD_POINTS: usize = 2000;

/// Names of the features (thesis section 6.2), in feature order.
pub const FEATURE_NAMES: [&str; 5] = ["border", "lane", "speed", "heading", "collision"];

const INDEX: &str = include_str!("../web/index.html");
const APP_JS: &str = include_str!("../web/app.js");
const APP_CSS: &str = include_str!("../web/app.css");

/// The running tool.
pub struct App {
    settings: Settings,
    machine: Machine,
    journal: Journal,
    /// Lines of the applied answers (journal order) with their answers.
    answered: Vec<(u64, Vec<Answer>, Value)>,
    road: Value,
}

/// Points of `p` every [`ROAD_STEP`] metres, shifted `offset` metres to the left of its
/// direction (0: the path itself; ±w/2 of a lane centre: the lane's edges).
fn polyline(p: &consim_core::road::Path, offset: f32) -> Value {
    let len = p.length();
    let n = ((len / ROAD_STEP) as usize).clamp(1, MAX_ROAD_POINTS);
    let pts: Vec<Value> = (0..=n)
        .map(|i| {
            let (xy, heading) = p.point_at(len * i as f32 / n as f32);
            let (sin, cos) = (libm::sinf(heading), libm::cosf(heading));
            json!([xy[0] - offset * sin, xy[1] + offset * cos])
        })
        .collect();
    Value::Array(pts)
}

/// The road of `s` to draw: borders, lane centres, lane edges (the markings), the NPC's
/// route.
fn road_of(s: &Settings) -> Result<Value, String> {
    let sc = s.scenario.config();
    let road = sc.road().map_err(|e| format!("road: {e:?}"))?;
    let npc = sc.npc_route().map_err(|e| format!("npc route: {e:?}"))?;
    let half = 0.5 * sc.geometry.lane_width;
    let edges: Vec<Value> = road
        .lanes()
        .iter()
        .flat_map(|l| [polyline(l, half), polyline(l, -half)])
        .collect();
    Ok(json!({
        "borders": road.borders().iter().map(|b| polyline(b, 0.0)).collect::<Vec<_>>(),
        "lanes": road.lanes().iter().map(|l| polyline(l, 0.0)).collect::<Vec<_>>(),
        "lane_edges": edges,
        "lane_half": half,
        "npc_route": polyline(&npc, 0.0),
    }))
}

fn rows(states: &[f32]) -> Value {
    Value::Array(states.chunks_exact(4).map(|r| json!(r)).collect())
}

fn query_json(q: &Query, about_equal: bool, dt: f32) -> Value {
    let segments: Vec<Value> = q
        .segments
        .iter()
        .map(|s| json!({"index": s.index, "start": s.start, "end": s.end}))
        .collect();
    let questions: Vec<Value> = q
        .questions
        .iter()
        .map(|(s, psi)| json!({"segment": s.index, "start": s.start, "end": s.end, "psi": psi}))
        .collect();
    json!({
        "id": q.id,
        "ask": ask_name(q.ask),
        "about_equal": about_equal,
        "dt": dt,
        "a": rows(&q.a),
        "b": rows(&q.b),
        "npc": rows(&q.npc),
        "segments": segments,
        "questions": questions,
        "information": q.information,
        "fingerprint": format!("{:016x}", q.fingerprint),
    })
}

fn estimate_json(e: &Estimate) -> Value {
    let d = e.mean.len();
    let sd: Vec<f32> = (0..d)
        .map(|i| {
            e.covariance
                .get(i * d + i)
                .map_or(0.0, |v| v.max(0.0).sqrt())
        })
        .collect();
    json!({
        "answers": e.answers,
        "features": FEATURE_NAMES,
        "mean": e.mean,
        "sd": sd,
        "covariance": e.covariance,
    })
}

fn now_ms() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

impl App {
    /// The tool for `s` on the journal at `path`, replaying what the journal holds.
    ///
    /// # Errors
    /// A message for an unwritable journal, a corrupt line or one that answers another query
    /// than the learner asks (with its line number), or a learner error.
    pub fn start(s: Settings, path: &Path) -> Result<App, String> {
        let (journal, replay) = Journal::open(path, &s)?;
        let mut machine = Machine::new(&s)?;
        let mut answered = Vec::new();
        let shown = path.display();
        for (n, e) in replay.entries {
            let Entry {
                answers,
                line,
                query,
                fingerprint,
            } = &e;
            machine
                .check_recorded(*query, *fingerprint)
                .map_err(|m| format!("journal {shown}: line {n}: {m}"))?;
            machine = machine
                .answered(answers)
                .map_err(|m| format!("journal {shown}: line {n}: {m}"))?;
            answered.push((*query, answers.clone(), line.clone()));
        }
        Ok(App {
            road: road_of(&s)?,
            settings: s,
            machine,
            journal,
            answered,
        })
    }

    /// Answers applied so far (queries).
    pub fn answered(&self) -> usize {
        self.answered.len()
    }

    /// The journal's path.
    pub fn journal_path(&self) -> &Path {
        self.journal.path()
    }

    fn state(&mut self) -> Result<Value, String> {
        let q = self.machine.query()?;
        let e = self.machine.estimate()?;
        let dt = self.settings.scenario.config().vehicle.dt;
        Ok(json!({
            "settings": header(&self.settings),
            "journal": self.journal.path().display().to_string(),
            "road": self.road,
            "answered": self.answered.len(),
            "query": query_json(&q, self.machine.about_equal(), dt),
            "posterior": estimate_json(&e),
        }))
    }

    fn export(&mut self) -> Result<Value, String> {
        let e = self.machine.estimate()?;
        let evidence: Vec<&Value> = self.answered.iter().map(|(_, _, l)| l).collect();
        Ok(json!({
            "settings": header(&self.settings),
            "posterior": estimate_json(&e),
            "evidence": evidence,
        }))
    }

    /// `POST /api/answer`: validates, journals (fsync), then applies.
    fn answer(&mut self, body: &[u8]) -> Response {
        let v: Value = match serde_json::from_slice(body) {
            Ok(v) => v,
            Err(e) => return Response::error(400, &format!("body is not JSON: {e}")),
        };
        let Some(id) = v["query"].as_u64() else {
            return Response::error(400, "no query id");
        };
        let answers = match answers_of(&v["answers"]) {
            Ok(a) => a,
            Err(m) => return Response::error(422, &m),
        };
        let current = self.machine.query_id();
        if id != current {
            if let Some((_, given, _)) = self.answered.iter().find(|(q, _, _)| *q == id) {
                if *given == answers {
                    return match self.state() {
                        Ok(mut s) => {
                            s["applied"] = json!(false);
                            s["duplicate"] = json!(true);
                            Response::json(200, &s)
                        }
                        Err(m) => Response::error(500, &m),
                    };
                }
                return Response::error(
                    409,
                    &format!("query {id} was already answered differently"),
                );
            }
            return Response::error(
                409,
                &format!("query {id} is not the current query ({current})"),
            );
        }
        let q = match self.machine.query() {
            Ok(q) => q,
            Err(m) => return Response::error(500, &m),
        };
        if answers.len() != q.questions.len() {
            return Response::error(
                422,
                &format!(
                    "{} answers given, query {id} asks {}",
                    answers.len(),
                    q.questions.len()
                ),
            );
        }
        if answers.contains(&Answer::AboutEqual) && !self.machine.about_equal() {
            return Response::error(422, "\"about equal\" is not enabled (start with --delta)");
        }
        let next = match self.machine.answered(&answers) {
            Ok(m) => m,
            Err(m) => return Response::error(422, &m),
        };
        let line = entry_line(&q, &answers, now_ms());
        if let Err(m) = self.journal.append(&line) {
            return Response::error(500, &m);
        }
        self.machine = next;
        self.answered.push((id, answers, line));
        match self.state() {
            Ok(mut s) => {
                s["applied"] = json!(true);
                Response::json(200, &s)
            }
            Err(m) => Response::error(500, &m),
        }
    }

    /// The response to `r`, served on `port`. Requests naming another host than 127.0.0.1
    /// or localhost (DNS rebinding) get 403; answers must come as `application/json`
    /// (so another web site's page cannot post one without a CORS preflight, which this
    /// server never grants): 415 otherwise.
    pub fn handle(&mut self, r: &Request, port: u16) -> Response {
        if let Some(h) = &r.host {
            let ok = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
            if !(h == "127.0.0.1" || h == "localhost" || ok.contains(h)) {
                return Response::error(403, &format!("host {h} is not this tool"));
            }
        }
        if r.method == "POST" && r.content_type.as_deref() != Some("application/json") {
            return Response::error(415, "answers must be sent as application/json");
        }
        let page = |ct, body: &str| Response {
            status: 200,
            content_type: ct,
            body: body.as_bytes().to_vec(),
        };
        let json_or_500 = |v: Result<Value, String>| match v {
            Ok(v) => Response::json(200, &v),
            Err(m) => Response::error(500, &m),
        };
        match (r.method.as_str(), r.path.as_str()) {
            ("GET", "/") => page("text/html; charset=utf-8", INDEX),
            ("GET", "/app.js") => page("text/javascript; charset=utf-8", APP_JS),
            ("GET", "/app.css") => page("text/css; charset=utf-8", APP_CSS),
            ("GET", "/favicon.ico") => Response {
                status: 204,
                content_type: "text/plain",
                body: Vec::new(),
            },
            ("GET", "/api/state") => json_or_500(self.state()),
            ("GET", "/export") => json_or_500(self.export()),
            ("POST", "/api/answer") => self.answer(&r.body),
            (_, "/" | "/app.js" | "/app.css" | "/api/state" | "/export" | "/api/answer") => {
                Response::error(405, "method not allowed")
            }
            _ => Response::error(404, "not found"),
        }
    }

    /// Serves `listener` forever, one connection at a time.
    pub fn serve(&mut self, listener: &TcpListener) {
        let port = listener.local_addr().map_or(0, |a| a.port());
        for stream in listener.incoming() {
            let Ok(mut s) = stream else { continue };
            let _ = s.set_read_timeout(Some(TIMEOUT));
            let _ = s.set_write_timeout(Some(TIMEOUT));
            let resp = match read_request(&mut s) {
                Ok(r) => self.handle(&r, port),
                Err(resp) => resp,
            };
            write_response(&mut s, &resp);
        }
    }
}
