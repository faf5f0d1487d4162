//! `cargo run -p xtask -- web [--port PORT]`: builds the browser page and serves it on
//! 127.0.0.1 until stopped (docs/WEB.md). `cargo run -p xtask -- web-timing [QUERY] [OUT.rgba]`
//! opens it in headless Chromium (WebGPU on SwiftShader) and prints the median time between
//! its first frames.

use anyhow::{bail, Result};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("web") => {
            let mut port = 8080u16;
            let mut build_only = false;
            let mut rest = args[1..].iter();
            while let Some(arg) = rest.next() {
                match arg.as_str() {
                    "--port" => {
                        let value = rest.next().map(String::as_str).unwrap_or("");
                        port = match value.parse() {
                            Ok(port) => port,
                            Err(_) => bail!("--port `{value}`: give a port number, 0 to 65535"),
                        };
                    }
                    "--build-only" => build_only = true,
                    other => {
                        bail!("unknown option `{other}`: web takes --port PORT and --build-only")
                    }
                }
            }
            let site = xtask::build_page()?;
            println!("built {}", site.display());
            if build_only {
                return Ok(());
            }
            let server = xtask::Server::start(&site, port)?;
            println!("serving cumulo on {} (Ctrl+C stops)", server.url(""));
            println!("open it in a browser with WebGPU; first options: ?preset=paper-fig9&time=1");
            loop {
                match server.next_report(std::time::Duration::from_secs(3600)) {
                    Some(xtask::Report::Frame(pixels)) => {
                        println!("the page posted a frame ({} bytes)", pixels.len())
                    }
                    Some(xtask::Report::Error(message)) => println!("the page says: {message}"),
                    Some(xtask::Report::Timing(text)) => println!("the page's frames: {text}"),
                    Some(xtask::Report::Settings(text)) => println!("a settings file: {text}"),
                    Some(xtask::Report::Saved { name, bytes }) => {
                        println!("the page saved {name} ({} bytes)", bytes.len())
                    }
                    None => {}
                }
            }
        }
        Some("web-timing") => {
            let query = args
                .get(1)
                .cloned()
                .unwrap_or_else(|| "?preset=paper-fig9&size=640x360&frames=31".into());
            let query = format!("{query}&report=1");
            let site = xtask::build_page()?;
            let chromium = xtask::ensure_chromium()?;
            let server = xtask::Server::start(&site, 0)?;
            let profile = xtask::web_target_dir().join(format!("profile-{}", server.port));
            let _browser = xtask::open_headless(&chromium, &server.url(&query), &profile)?;
            let mut timing = None;
            while timing.is_none() {
                match server.next_report(std::time::Duration::from_secs(600)) {
                    Some(xtask::Report::Timing(text)) => timing = Some(text),
                    Some(xtask::Report::Frame(pixels)) => {
                        if let Some(out) = args.get(2) {
                            std::fs::write(out, &pixels)?;
                            println!("wrote the first frame to {out} (RGBA8, {} bytes)", pixels.len());
                        }
                    }
                    Some(xtask::Report::Error(message)) => bail!("the page says: {message}"),
                    Some(xtask::Report::Settings(_) | xtask::Report::Saved { .. }) => {}
                    None => bail!("the page reported no timing within 10 minutes"),
                }
            }
            let _ = std::fs::remove_dir_all(&profile);
            println!("{query}: {}", timing.unwrap_or_default());
            Ok(())
        }
        _ => bail!(
            "usage: cargo run -p xtask -- web [--port PORT] [--build-only]\n       cargo run -p xtask -- web-timing [QUERY] [OUT.rgba]"
        ),
    }
}
