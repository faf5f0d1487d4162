//! The page on `wasm32-unknown-unknown`: the viewer (`cumulo-viewer`, the same panels as
//! `cumulo view`) on a WebGPU canvas through eframe's web runner. Files are downloads and the
//! browser's file picker; whatever keeps the viewer from starting is written on the page.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use cumulo::Settings;
use cumulo_viewer::{Pixels, Platform, ViewerApp};
use eframe::{egui_wgpu, wgpu};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use crate::PageOptions;

/// Writes `text` into the page's status line (`#status`) and shows it.
fn status(text: &str) {
    let element = web_sys::window()
        .and_then(|window| window.document())
        .and_then(|document| document.get_element_by_id("status"));
    if let Some(element) = element {
        element.set_text_content(Some(text));
        let _ = element.set_attribute("class", "shown");
    }
}

/// Says on the page that cumulo cannot run here, and why; with `report`, posts it too.
fn fail(message: &str, report: bool) {
    status(&format!("cumulo cannot run here: {message}"));
    if report {
        post("/error", &JsValue::from_str(message));
    }
}

/// Posts `body` to `path` on the server that served the page (the test's report).
fn post(path: &str, body: &JsValue) {
    let init = web_sys::RequestInit::new();
    init.set_method("POST");
    init.set_body(body);
    if let Some(window) = web_sys::window() {
        let _ = window.fetch_with_str_and_init(path, &init);
    }
}

fn post_bytes(path: &str, bytes: &[u8]) {
    post(path, &js_sys::Uint8Array::from(bytes).into());
}

/// Offers `bytes` to the user as a download called `name`.
fn download(name: &str, bytes: &[u8]) -> Result<(), String> {
    let document = web_sys::window()
        .and_then(|window| window.document())
        .ok_or("no document")?;
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let blob = web_sys::Blob::new_with_u8_array_sequence(&parts)
        .map_err(|_| "the browser refused to make the file")?;
    let url = web_sys::Url::create_object_url_with_blob(&blob)
        .map_err(|_| "the browser refused to make the file's address")?;
    let link: web_sys::HtmlAnchorElement = document
        .create_element("a")
        .map_err(|_| "no link")?
        .dyn_into()
        .map_err(|_| "no link")?;
    link.set_href(&url);
    link.set_download(name);
    link.click();
    let _ = web_sys::Url::revoke_object_url(&url);
    Ok(())
}

/// A file handed to the page (picked by the user, or fetched for `settings=FILE`): its name and
/// bytes, waiting for the viewer's next frame.
type Inbox = Rc<RefCell<Option<(String, Vec<u8>)>>>;

/// What a file in the inbox is: settings, a sphere list or an OpenVDB file (by its name).
#[derive(Clone, Copy, PartialEq, Eq)]
enum FileKind {
    Settings,
    SphereList,
    Vdb,
    Weather,
}

impl FileKind {
    fn of(name: &str) -> Self {
        if cumulo_viewer::is_vdb_file(name) {
            Self::Vdb
        } else if cumulo_viewer::is_weather_file(name) {
            Self::Weather
        } else if cumulo_viewer::is_sphere_list(name) {
            Self::SphereList
        } else {
            Self::Settings
        }
    }
}

/// The bytes of a JavaScript ArrayBuffer.
fn buffer_bytes(buffer: &JsValue) -> Vec<u8> {
    js_sys::Uint8Array::new(buffer).to_vec()
}

/// Fetches `name` from the page's server into `inbox`; on failure, says so to the server.
fn fetch_settings(name: String, inbox: Inbox) {
    wasm_bindgen_futures::spawn_local(async move {
        let fetched = async {
            let window = web_sys::window().ok_or("no window")?;
            let response: web_sys::Response =
                wasm_bindgen_futures::JsFuture::from(window.fetch_with_str(&name))
                    .await
                    .map_err(|_| "the request failed")?
                    .dyn_into()
                    .map_err(|_| "not a response")?;
            if !response.ok() {
                return Err("the server has no such file");
            }
            let buffer = wasm_bindgen_futures::JsFuture::from(
                response
                    .array_buffer()
                    .map_err(|_| "the response has no body")?,
            )
            .await
            .map_err(|_| "the file could not be read")?;
            Ok(buffer_bytes(&buffer))
        }
        .await;
        match fetched {
            Ok(bytes) => *inbox.borrow_mut() = Some((name, bytes)),
            Err(why) => post(
                "/settings",
                &JsValue::from_str(&format!("refused: {name}: {why}")),
            ),
        }
    });
}

/// The page's `<input type=file id=load>`: what the user picks arrives in `inbox`.
fn listen_for_picked_files(inbox: &Inbox) -> Result<(), String> {
    let input = file_input()?;
    let inbox = Rc::clone(inbox);
    let picker = input.clone();
    let on_change = Closure::<dyn FnMut()>::new(move || {
        let Some(file) = picker.files().and_then(|files| files.get(0)) else {
            return;
        };
        let inbox = Rc::clone(&inbox);
        let name = file.name();
        wasm_bindgen_futures::spawn_local(async move {
            let buffer = wasm_bindgen_futures::JsFuture::from(file.array_buffer()).await;
            let bytes = buffer.map(|b| buffer_bytes(&b)).unwrap_or_default();
            *inbox.borrow_mut() = Some((name, bytes));
        });
        // The same file picked again is a change too.
        picker.set_value("");
    });
    input
        .add_event_listener_with_callback("change", on_change.as_ref().unchecked_ref())
        .map_err(|_| "the file picker cannot be listened to")?;
    on_change.forget();
    Ok(())
}

fn file_input() -> Result<web_sys::HtmlInputElement, String> {
    web_sys::window()
        .and_then(|window| window.document())
        .and_then(|document| document.get_element_by_id("load"))
        .ok_or("the page has no file input #load")?
        .dyn_into()
        .map_err(|_| "#load is not an input".to_string())
}

fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|window| window.performance())
        .map_or(0.0, |performance| performance.now())
}

/// The browser as the viewer's platform.
struct Browser {
    options: PageOptions,
    inbox: Inbox,
    /// Post the next drawn frame too (after a settings file was handed over, with `report`).
    report_next: bool,
    /// When each frame was drawn (ms), for `frames=N`.
    frame_times: Vec<f64>,
}

impl Browser {
    /// The file in the inbox, taken where it is of `kind`; left there otherwise.
    fn take_file(&self, kind: FileKind) -> Option<(String, Vec<u8>)> {
        let mut inbox = self.inbox.borrow_mut();
        let wanted = inbox
            .as_ref()
            .is_some_and(|(name, _)| FileKind::of(name) == kind);
        if wanted {
            inbox.take()
        } else {
            None
        }
    }
}

impl Platform for Browser {
    fn save(&mut self, name: &str, bytes: &[u8]) -> Result<String, String> {
        if self.options.report {
            // Headless, nobody is there to take a download: the test's server takes it.
            post_bytes(&format!("/saved/{name}"), bytes);
            return Ok(format!("posted {name}"));
        }
        download(name, bytes).map(|()| format!("downloaded {name}"))
    }

    fn open_settings_file(&mut self, _name: &str) {
        match file_input() {
            Ok(input) => input.click(),
            Err(e) => status(&e),
        }
    }

    fn take_settings_file(&mut self) -> Option<(String, Result<Settings, String>)> {
        // A sphere list or a VDB file waits for its own taker.
        let (name, bytes) = self.take_file(FileKind::Settings)?;
        let settings = String::from_utf8(bytes)
            .map_err(|_| "the file is not text (settings are TOML)".to_string())
            .and_then(|text| crate::settings_from_file_text(&text))
            .map_err(|e| format!("{name}: {e}"));
        Some((name, settings))
    }

    fn take_sphere_list(
        &mut self,
    ) -> Option<(String, Result<cumulo::spheres::SphereList, String>)> {
        let (name, bytes) = self.take_file(FileKind::SphereList)?;
        let list = cumulo::spheres::SphereList::parse(&name, &bytes).map_err(|e| e.to_string());
        Some((name, list))
    }

    fn take_vdb_file(&mut self) -> Option<(String, Result<Vec<u8>, String>)> {
        let (name, bytes) = self.take_file(FileKind::Vdb)?;
        Some((name, Ok(bytes)))
    }

    fn take_weather_file(&mut self) -> Option<(String, Result<Vec<u8>, String>)> {
        let (name, bytes) = self.take_file(FileKind::Weather)?;
        Some((name, Ok(bytes)))
    }

    fn settings_file_outcome(&mut self, name: &str, outcome: Result<(), &str>) {
        if self.options.report {
            let text = match outcome {
                Ok(()) => format!("applied {name}"),
                Err(why) => format!("refused: {why}"),
            };
            post("/settings", &JsValue::from_str(&text));
            self.report_next = true;
        }
    }

    fn frame_drawn(&mut self, frame: u32) -> bool {
        if frame == 0 {
            if let Some(name) = self.options.settings_file.clone() {
                fetch_settings(name, Rc::clone(&self.inbox));
            }
        }
        let timing = self.options.timing_frames as usize;
        if self.options.report && timing > 0 && self.frame_times.len() < timing {
            self.frame_times.push(now_ms());
            if self.frame_times.len() == timing {
                let mut intervals: Vec<f64> =
                    self.frame_times.windows(2).map(|w| w[1] - w[0]).collect();
                intervals.sort_by(f64::total_cmp);
                let median = intervals[intervals.len() / 2];
                post("/timing", &JsValue::from_str(&format!("{median:.1}")));
            }
        }
        self.options.report && (frame == 0 || std::mem::take(&mut self.report_next))
    }

    fn cloud_frame(&mut self, pixels: &Pixels) {
        post_bytes("/result", &pixels.rgba);
    }

    fn device_lost(&mut self, reason: &str) {
        fail(
            &format!("the WebGPU device was lost ({reason}); reload the page"),
            self.options.report,
        );
    }

    fn gpu_error(&mut self, message: &str) {
        if self.options.report {
            post(
                "/error",
                &JsValue::from_str(&format!("wgpu error: {message}")),
            );
        }
    }

    fn file_field_hint(&self) -> &'static str {
        "the name Save and screenshots download as; Load opens the browser's file picker"
    }
}

/// The presets' names.
#[wasm_bindgen]
pub fn presets() -> js_sys::Array {
    crate::preset_names()
        .into_iter()
        .map(JsValue::from_str)
        .collect()
}

#[wasm_bindgen(start)]
pub fn start() {
    let search = web_sys::window()
        .and_then(|window| window.location().search().ok())
        .unwrap_or_default();
    let report = search.contains("report=1");
    // A panic would otherwise leave only "unreachable" in the console and a still canvas.
    std::panic::set_hook(Box::new(move |info| {
        if cumulo_viewer::device_was_lost() {
            // egui's painter gives up on a lost device; the page already says why.
            return;
        }
        let message = format!("internal error: {info}");
        status(&format!("cumulo stopped: {message}"));
        if report {
            post("/error", &JsValue::from_str(&message));
        }
    }));
    let _ = eframe::WebLogger::init(log::LevelFilter::Warn);
    let options = match PageOptions::from_query(&search) {
        Ok(options) => options,
        Err(message) => {
            fail(&message, report);
            return;
        }
    };
    wasm_bindgen_futures::spawn_local(async move {
        if let Err(message) = run(options).await {
            fail(&message, report);
        }
    });
}

async fn run(options: PageOptions) -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let canvas: web_sys::HtmlCanvasElement = document
        .get_element_by_id("cumulo")
        .ok_or("the page has no canvas #cumulo")?
        .dyn_into()
        .map_err(|_| "#cumulo is not a canvas")?;
    let has_webgpu = js_sys::Reflect::get(&window.navigator(), &JsValue::from_str("gpu"))
        .map(|gpu| !gpu.is_undefined())
        .unwrap_or(false);
    if !has_webgpu {
        return Err(
            "this browser has no WebGPU (navigator.gpu is missing); use a recent Chrome or \
             Edge, or Firefox / Safari with WebGPU on"
                .into(),
        );
    }
    let viewer_options = options.viewer_options()?;
    let inbox: Inbox = Rc::default();
    listen_for_picked_files(&inbox)?;
    let platform = Browser {
        options,
        inbox,
        report_next: false,
        frame_times: Vec::new(),
    };
    let setup = egui_wgpu::WgpuSetupCreateNew {
        device_descriptor: Arc::new(cumulo_viewer::device_descriptor),
        instance_descriptor: wgpu::InstanceDescriptor {
            backends: wgpu::Backends::BROWSER_WEBGPU,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        },
        ..egui_wgpu::WgpuSetupCreateNew::without_display_handle()
    };
    let web_options = eframe::WebOptions {
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        ..Default::default()
    };
    let runner = eframe::WebRunner::new();
    runner
        .start(
            canvas,
            web_options,
            Box::new(move |cc| {
                let app = ViewerApp::new(cc, viewer_options, Box::new(platform))
                    .map_err(|e| format!("{e:#}"))?;
                Ok(Box::new(app))
            }),
        )
        .await
        .map_err(|e| {
            e.as_string()
                .unwrap_or_else(|| format!("the viewer could not start: {e:?}"))
        })?;
    // The runner lives as long as the page.
    std::mem::forget(runner);
    Ok(())
}
