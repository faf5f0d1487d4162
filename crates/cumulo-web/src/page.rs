//! The page on `wasm32-unknown-unknown`: WebGPU through wgpu, the library's `Renderer` into
//! the canvas each animation frame, errors written on the page.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::{Arc, Mutex};

use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use crate::PageOptions;

/// Writes `text` into the page's status line (`#status`).
fn status(text: &str) {
    let element = web_sys::window()
        .and_then(|window| window.document())
        .and_then(|document| document.get_element_by_id("status"));
    if let Some(element) = element {
        element.set_text_content(Some(text));
    }
}

/// Says on the page that the page cannot draw, and why; with `report`, posts it too.
fn fail(message: &str, report: bool) {
    status(&format!("cumulo cannot draw here: {message}"));
    if report {
        post("/error", message.to_string());
    }
}

/// Posts `body` to `path` on the server that served the page (the test's report).
fn post(path: &str, body: String) {
    post_body(path, &JsValue::from_str(&body));
}

fn post_body(path: &str, body: &JsValue) {
    let init = web_sys::RequestInit::new();
    init.set_method("POST");
    init.set_body(body);
    if let Some(window) = web_sys::window() {
        let _ = window.fetch_with_str_and_init(path, &init);
    }
}

thread_local! {
    /// Settings text handed to the page (its "Load settings" or `settings=FILE`), applied at
    /// the next frame.
    static INBOX: RefCell<Option<String>> = const { RefCell::new(None) };
    /// The settings drawn now, as TOML, for "Save settings".
    static CURRENT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Hands settings TOML to the page: applied at the next frame if valid; otherwise the page
/// shows why and keeps drawing what it drew.
#[wasm_bindgen]
pub fn load_settings(text: String) {
    INBOX.with(|inbox| *inbox.borrow_mut() = Some(text));
}

/// The settings drawn now, as TOML (every key written).
#[wasm_bindgen]
pub fn settings_toml() -> String {
    CURRENT.with(|current| current.borrow().clone())
}

/// Fetches `name` from the page's server and hands it to [`load_settings`].
fn fetch_settings(name: String) {
    wasm_bindgen_futures::spawn_local(async move {
        let text = async {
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
            let text = wasm_bindgen_futures::JsFuture::from(
                response.text().map_err(|_| "the response has no text")?,
            )
            .await
            .map_err(|_| "the file could not be read")?;
            text.as_string().ok_or("the file is not text")
        }
        .await;
        match text {
            Ok(text) => load_settings(text),
            Err(why) => post("/settings", format!("refused: {name}: {why}")),
        }
    });
}

/// The presets' names, for the page's menu.
#[wasm_bindgen]
pub fn presets() -> js_sys::Array {
    crate::preset_names()
        .into_iter()
        .map(JsValue::from_str)
        .collect()
}

#[wasm_bindgen(start)]
pub fn start() {
    // A panic would otherwise leave only "unreachable" in the console and a still canvas.
    std::panic::set_hook(Box::new(|info| {
        let message = format!("internal error: {info}");
        status(&format!("cumulo stopped: {message}"));
        post("/error", message);
    }));
    let search = web_sys::window()
        .and_then(|window| window.location().search().ok())
        .unwrap_or_default();
    let options = match PageOptions::from_query(&search) {
        Ok(options) => options,
        Err(message) => {
            fail(&message, search.contains("report=1"));
            return;
        }
    };
    wasm_bindgen_futures::spawn_local(async move {
        let report = options.report;
        if let Err(message) = run(options).await {
            fail(&message, report);
        }
    });
}

/// What each animation frame needs.
struct Page {
    options: PageOptions,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: cumulo::Renderer,
    camera: cumulo::Camera,
    started: f64,
    frames: u32,
    /// When each frame was drawn (ms), for `frames=N`.
    frame_times: Vec<f64>,
    /// Post the next frame too (after a settings file was handed over, with `report`).
    report_next: bool,
    /// wgpu errors seen, shown on the page.
    errors: Arc<Mutex<Vec<String>>>,
}

async fn run(options: PageOptions) -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let canvas: web_sys::HtmlCanvasElement = document
        .get_element_by_id("cumulo")
        .ok_or("the page has no canvas #cumulo")?
        .dyn_into()
        .map_err(|_| "#cumulo is not a canvas")?;
    canvas.set_width(options.width);
    canvas.set_height(options.height);
    let settings = options.settings()?;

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
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::BROWSER_WEBGPU,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let surface = instance
        .create_surface(wgpu::SurfaceTarget::Canvas(canvas.clone()))
        .map_err(|e| format!("the canvas cannot show WebGPU: {e}"))?;
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        })
        .await
        .map_err(|e| format!("no WebGPU adapter: {e}"))?;
    cumulo::Renderer::check_adapter(&adapter).map_err(|e| e.to_string())?;
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("cumulo::web_device"),
            required_limits: cumulo::Renderer::required_limits(&adapter),
            ..Default::default()
        })
        .await
        .map_err(|e| format!("the WebGPU device could not be created: {e}"))?;
    let errors: Arc<Mutex<Vec<String>>> = Arc::default();
    let sink = Arc::clone(&errors);
    device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
        if let Ok(mut errors) = sink.lock() {
            errors.push(error.to_string());
        }
    }));

    device.set_device_lost_callback(|reason, message| {
        let text = format!("the WebGPU device was lost ({reason:?}): {message}");
        status(&text);
        post("/error", text);
    });
    let capabilities = surface.get_capabilities(&adapter);
    // The browser's preferred format first (Chromium's swap chains take bgra8unorm).
    let format = capabilities
        .formats
        .iter()
        .copied()
        .find(|format| cumulo::renderer::SUPPORTED_TARGET_FORMATS.contains(format))
        .ok_or_else(|| {
            format!(
                "the canvas offers no format cumulo draws into ({:?})",
                capabilities.formats
            )
        })?;
    let mut config = surface
        .get_default_config(&adapter, options.width, options.height)
        .ok_or("the canvas cannot be configured for this adapter")?;
    config.format = format;
    // COPY_SRC where the page reports its frame: the canvas's own texture is read back (WebGPU
    // allows it on a canvas, though wgpu's capabilities list only RENDER_ATTACHMENT there).
    config.usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
    if options.report {
        config.usage |= wgpu::TextureUsages::COPY_SRC;
    }
    config.alpha_mode = wgpu::CompositeAlphaMode::Opaque;
    config.view_formats.clear();
    surface.configure(&device, &config);
    let renderer =
        cumulo::Renderer::new(&device, &queue, format, &settings).map_err(|e| e.to_string())?;
    let camera = cumulo::Camera::from(&settings.camera);
    CURRENT.with(|current| *current.borrow_mut() = settings.to_toml_string());
    let started = window.performance().map_or(0.0, |p| p.now());
    status(&format!(
        "{} at {}x{} on {} ({:?})",
        options.preset,
        options.width,
        options.height,
        adapter.get_info().name,
        format
    ));
    let page = Rc::new(RefCell::new(Page {
        options,
        surface,
        device,
        queue,
        renderer,
        camera,
        started,
        frames: 0,
        frame_times: Vec::new(),
        report_next: false,
        errors,
    }));
    animate(page);
    Ok(())
}

/// The animation frame's callback, which asks for itself again.
type FrameCallback = Rc<RefCell<Option<Closure<dyn FnMut(f64)>>>>;

/// Draws a frame now and asks for the next one.
fn animate(page: Rc<RefCell<Page>>) {
    let callback: FrameCallback = Rc::default();
    let next = Rc::clone(&callback);
    *callback.borrow_mut() = Some(Closure::new(move |now: f64| {
        let drawn = page.borrow_mut().frame(now);
        let keep_going = match drawn {
            Ok(()) => true,
            Err(message) => {
                let report = page.borrow().options.report;
                fail(&message, report);
                false
            }
        };
        if keep_going {
            request_frame(&next);
        }
    }));
    request_frame(&callback);
}

fn request_frame(callback: &FrameCallback) {
    if let (Some(window), Some(closure)) = (web_sys::window(), callback.borrow().as_ref()) {
        let _ = window.request_animation_frame(closure.as_ref().unchecked_ref());
    }
}

impl Page {
    /// Records a copy of the canvas's texture (this frame, as shown) into a buffer to read;
    /// returns the buffer and its padded row length.
    fn copy_back(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> wgpu::Buffer {
        let (width, height) = (self.options.width, self.options.height);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cumulo::web_readback"),
            size: u64::from(padded_row(width) * height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row(width)),
                    rows_per_image: Some(height),
                },
            },
            texture.size(),
        );
        buffer
    }

    /// Applies settings handed to the page since the last frame, or says why not and keeps
    /// the current ones; with `settings=FILE`, asks for the file after the first frame.
    fn take_settings(&mut self) {
        if self.frames == 1 {
            if let Some(name) = self.options.settings_file.clone() {
                fetch_settings(name);
            }
        }
        let Some(text) = INBOX.with(|inbox| inbox.borrow_mut().take()) else {
            return;
        };
        let outcome = crate::settings_from_file_text(&text).and_then(|settings| {
            self.renderer
                .set_settings(&self.device, &self.queue, &settings)
                .map_err(|e| e.to_string())?;
            self.camera = cumulo::Camera::from(&settings.camera);
            CURRENT.with(|current| *current.borrow_mut() = settings.to_toml_string());
            Ok(())
        });
        match &outcome {
            Ok(()) => status("the settings file was applied"),
            Err(message) => status(&format!(
                "the settings file was refused, the clouds keep their settings: {message}"
            )),
        }
        if self.options.report {
            post(
                "/settings",
                match outcome {
                    Ok(()) => "applied".into(),
                    Err(message) => format!("refused: {message}"),
                },
            );
            self.report_next = true;
        }
    }

    /// With `frames=N`: records when this frame was drawn and, at the Nth, posts the median
    /// time between frames.
    fn time_frame(&mut self, now: f64) {
        let wanted = self.options.timing_frames as usize;
        if !self.options.report || wanted == 0 || self.frame_times.len() >= wanted {
            return;
        }
        self.frame_times.push(now);
        if self.frame_times.len() == wanted {
            let mut gaps: Vec<f64> = self.frame_times.windows(2).map(|w| w[1] - w[0]).collect();
            gaps.sort_by(f64::total_cmp);
            let median = gaps[gaps.len() / 2];
            post(
                "/timing",
                format!("median {median:.1} ms between {} frames", gaps.len() + 1),
            );
        }
    }

    fn frame(&mut self, now: f64) -> Result<(), String> {
        if let Some(error) = self.errors.lock().ok().and_then(|e| e.first().cloned()) {
            return Err(format!("WebGPU reported an error: {error}"));
        }
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(frame)
            | wgpu::CurrentSurfaceTexture::Suboptimal(frame) => frame,
            wgpu::CurrentSurfaceTexture::Timeout => return Ok(()),
            wgpu::CurrentSurfaceTexture::Occluded => return Ok(()),
            _ => return Err("the canvas gave no frame (outdated or lost)".into()),
        };
        let view = frame.texture.create_view(&Default::default());
        let time = self
            .options
            .time
            .unwrap_or(((now - self.started) / 1000.0) as f32);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        self.renderer
            .render(
                &self.device,
                &self.queue,
                &mut encoder,
                &cumulo::Target {
                    view: &view,
                    width: self.options.width,
                    height: self.options.height,
                },
                &self.camera,
                time,
            )
            .map_err(|e| e.to_string())?;
        self.take_settings();
        let format = frame.texture.format();
        let wanted = self.frames == 0 || std::mem::take(&mut self.report_next);
        let readback =
            (self.options.report && wanted).then(|| self.copy_back(&mut encoder, &frame.texture));
        self.queue.submit([encoder.finish()]);
        self.renderer.after_submit();
        self.frames += 1;
        self.time_frame(now);
        if let Some(buffer) = readback {
            // The canvas's first frame goes to the test's server.
            let padded_row = padded_row(self.options.width);
            let (width, height) = (self.options.width, self.options.height);
            let swap = format == wgpu::TextureFormat::Bgra8Unorm;
            let mapped = buffer.clone();
            let errors = Arc::clone(&self.errors);
            buffer
                .slice(..)
                .map_async(wgpu::MapMode::Read, move |result| {
                    if let Err(error) = result {
                        let seen = errors.lock().map(|e| e.join("; ")).unwrap_or_default();
                        post(
                            "/error",
                            format!("the canvas could not be read back: {error} ({seen})"),
                        );
                        return;
                    }
                    let Ok(rows) = mapped.slice(..).get_mapped_range() else {
                        post("/error", "the canvas's copy could not be mapped".into());
                        return;
                    };
                    let mut pixels = Vec::with_capacity((width * height * 4) as usize);
                    for row in rows.chunks(padded_row as usize).take(height as usize) {
                        pixels.extend_from_slice(&row[..(width * 4) as usize]);
                    }
                    drop(rows);
                    mapped.unmap();
                    if swap {
                        pixels.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
                    }
                    post_body("/result", &js_sys::Uint8Array::from(&pixels[..]).into());
                });
        }
        self.queue.present(frame);
        Ok(())
    }
}

/// A row of `width` RGBA8 pixels, padded as buffer copies need.
fn padded_row(width: u32) -> u32 {
    (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}
