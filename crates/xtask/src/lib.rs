//! cumulo's build tasks, as a library so the browser test drives the same steps as
//! `cargo run -p xtask -- web`: install the `wasm32-unknown-unknown` target and the
//! `wasm-bindgen-cli` that matches `Cargo.lock` (from crates.io) where missing, build
//! `cumulo-web` for the browser, and serve the page from 127.0.0.1.

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{bail, Context, Result};

/// The repository's root (this crate is `crates/xtask`).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Where the page's build goes: its own target folder, so a build started from inside
/// `cargo test` does not wait on the outer cargo's.
pub fn web_target_dir() -> PathBuf {
    root().join("target").join("web")
}

/// The version of `package` in the workspace's `Cargo.lock`.
pub fn locked_version(package: &str) -> Result<String> {
    let lock = std::fs::read_to_string(root().join("Cargo.lock")).context("reading Cargo.lock")?;
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == format!("name = \"{package}\"") {
            if let Some(version) = lines
                .next()
                .and_then(|l| l.trim().strip_prefix("version = \""))
                .and_then(|v| v.strip_suffix('"'))
            {
                return Ok(version.to_string());
            }
        }
    }
    bail!("{package} is not in Cargo.lock")
}

fn run(command: &mut Command) -> Result<()> {
    let shown = format!("{command:?}");
    let status = command
        .status()
        .with_context(|| format!("running {shown}"))?;
    if !status.success() {
        bail!("{shown} failed ({status})");
    }
    Ok(())
}

/// Adds the `wasm32-unknown-unknown` target with rustup where it is missing.
pub fn ensure_wasm_target() -> Result<()> {
    let installed = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .context("running rustup (the browser build needs rustup's wasm32 target)")?;
    if String::from_utf8_lossy(&installed.stdout)
        .lines()
        .any(|line| line.trim() == "wasm32-unknown-unknown")
    {
        return Ok(());
    }
    run(Command::new("rustup").args(["target", "add", "wasm32-unknown-unknown"]))
}

/// The `wasm-bindgen` command of the version in `Cargo.lock`: on the PATH, or installed from
/// crates.io into `target/tools` (the CLI and the library must be the same version).
pub fn ensure_wasm_bindgen() -> Result<PathBuf> {
    let version = locked_version("wasm-bindgen")?;
    let tools = root().join("target").join("tools");
    let local = tools.join("bin").join("wasm-bindgen");
    for candidate in [local.clone(), PathBuf::from("wasm-bindgen")] {
        if let Ok(output) = Command::new(&candidate).arg("--version").output() {
            if String::from_utf8_lossy(&output.stdout).contains(&version) {
                return Ok(candidate);
            }
        }
    }
    eprintln!("xtask: installing wasm-bindgen-cli {version} from crates.io (once)");
    let install = |locked: bool| {
        let mut command = Command::new("cargo");
        command.args([
            "install",
            "wasm-bindgen-cli",
            "--version",
            &format!("={version}"),
            // No TLS: the page's build needs none of the CLI's downloads (and rustls's
            // crypto is most of its compile time).
            "--no-default-features",
            "--root",
            &tools.to_string_lossy(),
        ]);
        if locked {
            command.arg("--locked");
        }
        run(&mut command)
    };
    // Its own lock file first; where the registry lacks a version it pins, the newest
    // compatible ones.
    if let Err(error) = install(true) {
        eprintln!("xtask: {error:#}; trying again without --locked");
        install(false)?;
    }
    Ok(local)
}

/// Builds the page (release) and returns its folder: `index.html`, `cumulo_web.js` and
/// `cumulo_web_bg.wasm`.
pub fn build_page() -> Result<PathBuf> {
    ensure_wasm_target()?;
    let bindgen = ensure_wasm_bindgen()?;
    let target_dir = web_target_dir();
    run(Command::new("cargo")
        .current_dir(root())
        .env("CARGO_TARGET_DIR", &target_dir)
        .args([
            "build",
            "-p",
            "cumulo-web",
            "--lib",
            "--release",
            "--target",
            "wasm32-unknown-unknown",
        ]))?;
    let site = target_dir.join("site");
    std::fs::create_dir_all(&site).context("creating the site folder")?;
    let wasm = target_dir
        .join("wasm32-unknown-unknown")
        .join("release")
        .join("cumulo_web.wasm");
    run(Command::new(&bindgen)
        .arg("--target")
        .arg("web")
        .arg("--no-typescript")
        .arg("--out-dir")
        .arg(&site)
        .arg(&wasm))?;
    std::fs::copy(
        root().join("crates/cumulo-web/static/index.html"),
        site.join("index.html"),
    )
    .context("copying index.html")?;
    Ok(site)
}

/// What the page posted back: a cloud image, a file it saved, or why it cannot draw.
#[derive(Debug, Clone, PartialEq)]
pub enum Report {
    /// `POST /result`: the viewer's cloud image (the first frame, and the one after a settings
    /// file), RGBA8 rows top to bottom (sRGB-encoded).
    Frame(Vec<u8>),
    /// `POST /saved/NAME`: a file the page saved (Save, the screenshot button), which it
    /// would otherwise offer as a download.
    Saved {
        /// The file's name.
        name: String,
        /// Its bytes.
        bytes: Vec<u8>,
    },
    /// `POST /error`: the message the page shows.
    Error(String),
    /// `POST /timing`: the median time between the page's first frames.
    Timing(String),
    /// `POST /settings`: what became of a settings file handed to the page (`applied` or
    /// `refused: WHY`).
    Settings(String),
}

/// A static file server on 127.0.0.1 for the page, which also takes the page's reports.
pub struct Server {
    /// The port it listens on.
    pub port: u16,
    reports: mpsc::Receiver<Report>,
}

impl Server {
    /// Serves `site` on 127.0.0.1:`port` (0: any free port) on a background thread.
    pub fn start(site: &Path, port: u16) -> Result<Self> {
        let listener = TcpListener::bind(("127.0.0.1", port))
            .with_context(|| format!("listening on 127.0.0.1:{port}"))?;
        let port = listener.local_addr()?.port();
        let (sender, reports) = mpsc::channel();
        let site = site.to_path_buf();
        std::thread::spawn(move || {
            for stream in listener.incoming().flatten() {
                let site = site.clone();
                let sender = sender.clone();
                std::thread::spawn(move || {
                    if let Err(error) = answer(stream, &site, &sender) {
                        eprintln!("xtask: a request failed: {error:#}");
                    }
                });
            }
        });
        Ok(Self { port, reports })
    }

    /// The page's address.
    pub fn url(&self, query: &str) -> String {
        format!("http://127.0.0.1:{}/index.html{query}", self.port)
    }

    /// The next report, waiting at most `timeout`.
    pub fn next_report(&self, timeout: Duration) -> Option<Report> {
        self.reports.recv_timeout(timeout).ok()
    }
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        Some("png") => "image/png",
        Some("toml") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// Answers one HTTP/1.1 request: a GET of a file under `site`, or a report.
fn answer(stream: TcpStream, site: &Path, reports: &mpsc::Sender<Report>) -> Result<()> {
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut request_line = String::new();
    reader.read_line(&mut request_line)?;
    let mut parts = request_line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or("/"));
    let mut headers = HashMap::new();
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line)? == 0 || line.trim().is_empty() {
            break;
        }
        if let Some((name, value)) = line.split_once(':') {
            headers.insert(name.trim().to_ascii_lowercase(), value.trim().to_string());
        }
    }
    let path = target.split('?').next().unwrap_or("/");
    let mut stream = stream;
    if method == "POST" {
        let length: usize = headers
            .get("content-length")
            .and_then(|v| v.parse().ok())
            .unwrap_or(0);
        let mut body = vec![0; length];
        reader.read_exact(&mut body)?;
        let report = match path {
            "/result" => Report::Frame(body),
            "/error" => Report::Error(String::from_utf8_lossy(&body).into_owned()),
            "/timing" => Report::Timing(String::from_utf8_lossy(&body).into_owned()),
            "/settings" => Report::Settings(String::from_utf8_lossy(&body).into_owned()),
            saved if saved.starts_with("/saved/") => Report::Saved {
                name: saved["/saved/".len()..].to_string(),
                bytes: body,
            },
            _ => {
                return respond(
                    &mut stream,
                    "404 Not Found",
                    "text/plain",
                    b"no such report",
                )
            }
        };
        let _ = reports.send(report);
        return respond(&mut stream, "200 OK", "text/plain", b"thanks");
    }
    let relative = path.trim_start_matches('/');
    let relative = if relative.is_empty() {
        "index.html"
    } else {
        relative
    };
    if relative
        .split('/')
        .any(|part| part == ".." || part.is_empty())
    {
        return respond(&mut stream, "404 Not Found", "text/plain", b"not found");
    }
    let file = site.join(relative);
    match std::fs::read(&file) {
        Ok(bytes) => respond(&mut stream, "200 OK", content_type(&file), &bytes),
        Err(_) => respond(&mut stream, "404 Not Found", "text/plain", b"not found"),
    }
}

fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8]) -> Result<()> {
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body)?;
    Ok(())
}

/// The browser the test drives: Debian's `chromium`, installed with apt where missing (as
/// root; otherwise the error says what to install).
pub fn ensure_chromium() -> Result<PathBuf> {
    for name in ["chromium", "chromium-browser"] {
        if Command::new(name)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return Ok(PathBuf::from(name));
        }
    }
    let root_user = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    if !root_user {
        bail!("chromium is not installed: install Debian's `chromium` package (apt-get install chromium)");
    }
    eprintln!("xtask: installing Debian's chromium (once)");
    run(Command::new("apt-get").arg("update").arg("-qq"))?;
    run(Command::new("apt-get")
        .args(["install", "-y", "-qq", "chromium"])
        .env("DEBIAN_FRONTEND", "noninteractive"))?;
    Ok(PathBuf::from("chromium"))
}

/// Chromium's flags for WebGPU on SwiftShader, headless, on these machines (docs/WEB.md).
/// Without the Vulkan ones, a WebGPU adapter and device exist but configuring a canvas
/// destroys the device ("Unable to create shared image").
pub const CHROMIUM_FLAGS: [&str; 10] = [
    "--headless=new",
    "--no-sandbox",
    "--enable-unsafe-webgpu",
    "--use-webgpu-adapter=swiftshader",
    "--enable-features=Vulkan",
    "--use-vulkan=swiftshader",
    "--use-angle=vulkan",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
    // The page's viewport: room for the viewer's panels beside the cloud.
    "--window-size=1024,640",
];

/// Opens `url` in headless chromium; the returned child is killed when dropped.
pub fn open_headless(chromium: &Path, url: &str, profile: &Path) -> Result<Browser> {
    let child = Command::new(chromium)
        .args(CHROMIUM_FLAGS)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(url)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .with_context(|| format!("starting {}", chromium.display()))?;
    Ok(Browser(child))
}

/// A running browser, killed when dropped.
pub struct Browser(std::process::Child);

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}
