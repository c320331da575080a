//! The kiosk window (winit 0.30): the same [`Renderer`] as the off-screen path, presenting
//! into a surface. Keys: S stress map on/off, K skeleton, P or Space pause, R reset camera
//! (and rewind), Left/Right orbit, Q or Escape quit.

use super::{FrameSource, RenderError, Renderer, Result};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Fullscreen, Window, WindowId};

/// How the window starts.
#[derive(Clone, Copy, Debug)]
pub struct WindowOptions {
    pub width: u32,
    pub height: u32,
    pub fullscreen: bool,
    pub stress_map: bool,
    pub skeleton: bool,
    /// Close by itself after this long (scripted screenshots, smoke tests).
    pub seconds: Option<f32>,
}

struct App {
    opts: WindowOptions,
    source: Box<dyn FrameSource>,
    window: Option<Arc<Window>>,
    renderer: Option<Renderer>,
    frame: Option<super::RenderFrame>,
    paused: bool,
    started: Instant,
    last_frame: Instant,
    fps: f32,
    error: Option<RenderError>,
}

/// Opens the window and draws frames from `source` until closed.
pub fn run_window(opts: WindowOptions, source: Box<dyn FrameSource>) -> Result<()> {
    let event_loop = EventLoop::new()
        .map_err(|e| RenderError::Window(format!("no display to open a window on: {e}")))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        opts,
        source,
        window: None,
        renderer: None,
        frame: None,
        paused: false,
        started: Instant::now(),
        last_frame: Instant::now(),
        fps: 0.0,
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| RenderError::Window(e.to_string()))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl App {
    fn open(&mut self, el: &ActiveEventLoop) -> Result<()> {
        let mut attrs = Window::default_attributes()
            .with_title("tryon")
            .with_inner_size(winit::dpi::PhysicalSize::new(
                self.opts.width,
                self.opts.height,
            ));
        if self.opts.fullscreen {
            attrs = attrs.with_fullscreen(Some(Fullscreen::Borderless(None)));
        }
        let window = Arc::new(
            el.create_window(attrs)
                .map_err(|e| RenderError::Window(e.to_string()))?,
        );
        let size = window.inner_size();
        let mut r = Renderer::new_window(window.clone(), size.width.max(1), size.height.max(1))?;
        eprintln!("adapter: {}", r.adapter_name());
        r.options.stress_map = self.opts.stress_map;
        r.options.skeleton = self.opts.skeleton;
        r.framing_smoothing = 0.9;
        r.hold_framing = true;
        self.window = Some(window);
        self.renderer = Some(r);
        Ok(())
    }

    fn draw(&mut self) -> Result<()> {
        let Some(r) = self.renderer.as_mut() else {
            return Ok(());
        };
        if !self.paused || self.frame.is_none() {
            match self.source.next_frame()? {
                Some(f) => self.frame = Some(f),
                None => self.source.rewind(),
            }
        }
        let dt = self.last_frame.elapsed().as_secs_f32();
        self.last_frame = Instant::now();
        if dt > 0.0 {
            self.fps = if self.fps == 0.0 {
                1.0 / dt
            } else {
                0.9 * self.fps + 0.1 / dt
            };
        }
        if let Some(f) = &mut self.frame {
            let now = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(0);
            let latency = f
                .captured_unix_ns
                .map(|t| format!("{:.1} ms", now.saturating_sub(t) as f64 / 1e6))
                .unwrap_or_else(|| "-".into());
            f.overlay = format!(
                "{:.0} fps  latency {latency}{}{}",
                self.fps,
                if self.paused { "  paused" } else { "" },
                if r.options.stress_map {
                    "  stress map"
                } else {
                    ""
                }
            );
            r.update(f);
        }
        r.render()?;
        Ok(())
    }

    fn key(&mut self, el: &ActiveEventLoop, key: &Key) {
        let Some(r) = self.renderer.as_mut() else {
            return;
        };
        match key.as_ref() {
            Key::Named(NamedKey::Escape) | Key::Character("q") => el.exit(),
            Key::Character("s") => r.options.stress_map = !r.options.stress_map,
            Key::Character("k") => r.options.skeleton = !r.options.skeleton,
            Key::Character("p") | Key::Named(NamedKey::Space) => self.paused = !self.paused,
            Key::Character("r") => {
                r.reset_camera();
                self.source.rewind();
            }
            Key::Named(NamedKey::ArrowLeft) => r.camera.yaw -= 0.15,
            Key::Named(NamedKey::ArrowRight) => r.camera.yaw += 0.15,
            _ => {}
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.window.is_none() {
            if let Err(e) = self.open(el) {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                if let Some(r) = self.renderer.as_mut() {
                    if size.width > 0 && size.height > 0 {
                        if let Err(e) = r.resize(size.width, size.height) {
                            self.error = Some(e);
                            el.exit();
                        }
                    }
                }
            }
            WindowEvent::KeyboardInput {
                event:
                    KeyEvent {
                        logical_key,
                        state: ElementState::Pressed,
                        ..
                    },
                ..
            } => self.key(el, &logical_key),
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.draw() {
                    self.error = Some(e);
                    el.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        if let Some(s) = self.opts.seconds {
            if self.started.elapsed() > Duration::from_secs_f32(s.max(0.0)) {
                el.exit();
                return;
            }
        }
        if let Some(w) = &self.window {
            w.request_redraw();
        }
    }
}
