//! `hetpatrol launch --view 127.0.0.1:8080`: the running fleet in a browser.
//!
//! A small HTTP/1.1 server on one thread of the launcher, reading what the monitor node holds:
//!
//! | path | what |
//! |---|---|
//! | `/` | the page: the render below, refreshed every second, and the metric curves |
//! | `/frame.png` | the fleet's state as the end-of-run PNG draws it: estimate, truth (in simulation), fleet with trails, both idleness maps |
//! | `/metrics.json` | every metrics report so far: `{"events": n, "rows": [{sim_time_s, coverage, weighted_idleness, estimate_w_rmse, mean_asv_idleness, mean_total_idleness}, …]}` |
//!
//! It listens on loopback unless given another address, which it then warns about: the page
//! needs no network. The render is made again only when new metrics came.
use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context, Result};
use hetpatrol_monitor::MonitorNode;
use hetpatrol_shell::Shutdown;

use crate::launch::LaunchPlan;

/// The page: an image refreshed every second and the curves drawn on a canvas.
const PAGE: &str = r##"<!doctype html>
<html><head><meta charset="utf-8"><title>hetpatrol fleet</title>
<style>body{font-family:sans-serif;background:#202020;color:#ddd;margin:1em}
img{max-width:100%;background:#fff}canvas{background:#fff;margin-top:1em}</style></head>
<body><h2>hetpatrol — the live fleet</h2><div id="status">waiting for the fleet…</div>
<img id="frame" alt="the fleet's state"><br>
<canvas id="curves" width="900" height="300"></canvas>
<script>
const series = [["coverage","#1f77b4"],["weighted_idleness","#ff7f0e"],
  ["estimate_w_rmse","#2ca02c"],["mean_asv_idleness","#d62728"],["mean_total_idleness","#9467bd"]];
function draw(rows){
  const c=document.getElementById("curves"),g=c.getContext("2d");
  g.clearRect(0,0,c.width,c.height);
  if(rows.length<2)return;
  const t0=rows[0].sim_time_s,t1=rows[rows.length-1].sim_time_s||1;
  series.forEach(([k,col],i)=>{g.strokeStyle=col;g.beginPath();
    rows.forEach((r,j)=>{const x=40+(c.width-60)*(r.sim_time_s-t0)/Math.max(t1-t0,1e-9);
      const y=c.height-20-(c.height-40)*Math.min(Math.max(r[k],0),1);
      j?g.lineTo(x,y):g.moveTo(x,y);});g.stroke();
    g.fillStyle=col;g.fillText(k,50+i*170,12);});
}
async function tick(){
  try{const m=await (await fetch("/metrics.json")).json();
    const last=m.rows[m.rows.length-1];
    document.getElementById("status").textContent=last?
      `event ${m.events} · sim time ${last.sim_time_s.toFixed(0)} s · coverage ${(100*last.coverage).toFixed(1)} %`:
      "waiting for the fleet…";
    document.getElementById("frame").src="/frame.png?n="+m.events;draw(m.rows);
  }catch(e){document.getElementById("status").textContent="the fleet has stopped";}
}
tick();setInterval(tick,1000);
</script></body></html>
"##;

/// The viewer's thread.
pub struct Viewer {
    handle: JoinHandle<()>,
    addr: SocketAddr,
}

impl Viewer {
    /// Serves `plan`'s fleet as the monitor `seen` holds it on `addr` until `shutdown`.
    ///
    /// # Errors
    /// An address that cannot be bound.
    pub fn start(
        addr: SocketAddr,
        plan: &LaunchPlan,
        seen: Arc<Mutex<MonitorNode>>,
        shutdown: Shutdown,
    ) -> Result<Viewer> {
        if !addr.ip().is_loopback() {
            tracing::warn!("the live view listens on {addr}, beyond this machine");
        }
        let listener = TcpListener::bind(addr).with_context(|| format!("--view {addr}"))?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let dir = tempfile::tempdir().context("a folder for the live view's renders")?;
        let plan = plan.clone();
        let handle = std::thread::Builder::new()
            .name("live view".into())
            .spawn(move || {
                let mut cache: Option<(u64, Vec<u8>)> = None;
                while !shutdown.requested() {
                    match listener.accept() {
                        Ok((stream, _)) => {
                            if let Err(e) = answer(stream, &plan, &seen, dir.path(), &mut cache) {
                                tracing::debug!("live view: {e:#}");
                            }
                        }
                        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        Err(e) => tracing::warn!("live view: {e}"),
                    }
                }
            })?;
        tracing::info!("the live view is at http://{addr}/");
        Ok(Viewer { handle, addr })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Waits for its thread (after the shutdown it was given).
    pub fn join(self) {
        let _ = self.handle.join();
    }
}

/// Answers one request.
fn answer(
    mut stream: TcpStream,
    plan: &LaunchPlan,
    seen: &Mutex<MonitorNode>,
    dir: &std::path::Path,
    cache: &mut Option<(u64, Vec<u8>)>,
) -> Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(Duration::from_secs(2)))?;
    let mut line = String::new();
    BufReader::new(&stream).read_line(&mut line)?;
    let path = line.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split('?').next().unwrap_or("/");
    let (status, kind, body): (&str, &str, Vec<u8>) = match path {
        "/" => (
            "200 OK",
            "text/html; charset=utf-8",
            PAGE.as_bytes().to_vec(),
        ),
        "/metrics.json" => {
            let m = lock(seen);
            ("200 OK", "application/json", metrics_json(&m).into_bytes())
        }
        "/frame.png" => {
            let n = lock(seen).received();
            let fresh = cache.as_ref().is_some_and(|(k, _)| *k == n);
            if !fresh {
                // A copy to render from: the monitor node goes on taking messages meanwhile.
                let m = lock(seen).clone();
                let png = dir.join("frame.png");
                crate::launch::render_state(plan, "live (DDS)", None, None, &m, &png)?;
                *cache = Some((m.received(), std::fs::read(&png)?));
            }
            let bytes = cache.as_ref().map(|(_, b)| b.clone()).unwrap_or_default();
            ("200 OK", "image/png", bytes)
        }
        _ => ("404 Not Found", "text/plain", b"not found\n".to_vec()),
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(&body)?;
    Ok(())
}

fn lock(m: &Mutex<MonitorNode>) -> std::sync::MutexGuard<'_, MonitorNode> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The metrics so far as the page reads them.
fn metrics_json(m: &MonitorNode) -> String {
    let rows: Vec<serde_json::Value> = m
        .metrics
        .iter()
        .map(|r| {
            serde_json::json!({
                "sim_time_s": r.sim_time_s,
                "coverage": r.coverage,
                "weighted_idleness": r.weighted_idleness,
                "estimate_w_rmse": r.estimate_w_rmse,
                "mean_asv_idleness": r.mean_asv_idleness,
                "mean_total_idleness": r.mean_total_idleness,
            })
        })
        .collect();
    let events = m.last().map_or(0, |r| r.event_index);
    serde_json::json!({"events": events, "rows": rows}).to_string()
}
