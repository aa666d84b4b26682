//! The report page in a real browser: the system's headless Chromium, driven
//! over the DevTools protocol by `headless_chrome` (default features only, so
//! it never downloads a browser of its own; `.ci/run` installs Debian's
//! `chromium`).
//!
//! [`Checker::check`] opens a page by `file://`, as a reviewer opens CI's
//! artifact, and returns every problem a reader would meet, each in words:
//! an uncaught exception, a console error, a request for anything besides the
//! page itself, a wrong title or heading, a page that scrolls sideways, and a
//! figure that is missing, has no size, is hidden (display, visibility,
//! opacity, its own or an ancestor's), is covered by something else, or draws
//! nothing. An empty list is a pass. It can also write a full-page screenshot.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use headless_chrome::protocol::cdp::types::Event;
use headless_chrome::protocol::cdp::{Log, Network, Page, Runtime};
use headless_chrome::{Browser, LaunchOptions, Tab};
use serde::Deserialize;

/// The smallest figure a reader can read, CSS px. The page's figures are
/// about 1070 px wide in this window (1100 px SVGs at max-width 100 % of the
/// column); a figure squeezed to a sliver has a "nonzero" box and is still
/// broken.
const MIN_FIGURE_PX: (f64, f64) = (300.0, 150.0);

/// The browser window, CSS px: a laptop screen.
const WINDOW: (u32, u32) = (1280, 900);

/// The system's Chromium: `CHROME`, else the first Chrome or Chromium on PATH
/// (`chromium` on Debian). `Err` says why there is none.
pub fn find() -> Result<PathBuf, String> {
    headless_chrome::browser::default_executable()
}

/// Start headless Chromium at `path` in a fresh, empty profile: `profile` is
/// emptied first (one folder per test, under target/, so that no run leaves
/// profiles behind in the system's temporary folder).
///
/// `--no-sandbox`: CI runs as root, where Chromium refuses to start with its
/// sandbox; the page is our own file, opened offline. The flags that stop
/// background traffic (update checks, sync, QUIC, component updates) keep a
/// machine without a network from stalling it; `headless_chrome` adds
/// `--disable-background-networking`, `--disable-sync` and `--no-first-run`.
pub fn launch(path: &Path, profile: &Path) -> Result<Browser, String> {
    let _ = std::fs::remove_dir_all(profile);
    std::fs::create_dir_all(profile).map_err(|e| format!("{}: {e}", profile.display()))?;
    let args = ["--disable-gpu", "--disable-quic", "--disable-component-update"];
    let options = LaunchOptions {
        headless: true,
        sandbox: false,
        path: Some(path.to_path_buf()),
        window_size: Some(WINDOW),
        user_data_dir: Some(profile.to_path_buf()),
        args: args.iter().map(std::ffi::OsStr::new).collect(),
        idle_browser_timeout: Duration::from_secs(60),
        ..LaunchOptions::default()
    };
    Browser::new(options).map_err(|e| format!("starting {}: {e:#}", path.display()))
}

/// What the page should show.
pub struct Expect<'a> {
    /// The document's `<title>`.
    pub title: &'a str,
    /// How the `<h1>` begins.
    pub heading: &'a str,
    /// The `aria-label` of every figure (an inline `<svg>`) the page must show.
    pub figures: &'a [String],
}

/// One figure, `<figure>` or top-level `<svg>`, as laid out once scrolled into view.
#[derive(Debug, Deserialize)]
struct Figure {
    tag: String,
    label: String,
    width: f64,
    height: f64,
    display: String,
    visibility: String,
    opacity: String,
    /// `checkVisibility()` with opacity and visibility: false when it or an ancestor hides it.
    visible: bool,
    /// Part of the box lies in the viewport after scrolling to it.
    in_viewport: bool,
    /// What a click at the middle of its visible part would hit is this figure (or inside it).
    on_top: bool,
    /// What is at that point instead.
    hit: String,
    /// Drawn shapes and texts inside it.
    shapes: usize,
}

#[derive(Debug, Deserialize)]
struct Layout {
    title: String,
    h1: String,
    scroll_width: f64,
    inner_width: f64,
    figures: Vec<Figure>,
}

/// Lays out every figure (scrolling each into view) and returns a `Layout` as JSON.
const LAYOUT_JS: &str = r#"(() => {
  const els = [...document.querySelectorAll('figure, svg')].filter(e => !e.parentElement.closest('svg'));
  const figures = els.map(el => {
    el.scrollIntoView({block: 'start', inline: 'nearest', behavior: 'instant'});
    const r = el.getBoundingClientRect();
    const cs = getComputedStyle(el);
    const vis = {
      l: Math.max(r.left, 0), t: Math.max(r.top, 0),
      r: Math.min(r.right, innerWidth), b: Math.min(r.bottom, innerHeight),
    };
    const in_viewport = vis.r > vis.l && vis.b > vis.t;
    const hitEl = in_viewport ? document.elementFromPoint((vis.l + vis.r) / 2, (vis.t + vis.b) / 2) : null;
    const svg = el.tagName.toLowerCase() === 'svg' ? el : el.querySelector('svg');
    return {
      tag: el.tagName.toLowerCase(),
      label: (svg && svg.getAttribute('aria-label')) || '',
      width: r.width, height: r.height,
      display: cs.display, visibility: cs.visibility, opacity: cs.opacity,
      visible: el.checkVisibility({checkOpacity: true, checkVisibilityCSS: true}),
      in_viewport,
      on_top: !!hitEl && (hitEl === el || el.contains(hitEl)),
      hit: hitEl ? hitEl.tagName.toLowerCase() + (hitEl.id ? '#' + hitEl.id : '') : 'nothing',
      shapes: el.querySelectorAll('path, polyline, polygon, line, rect, circle, text').length,
    };
  });
  scrollTo(0, 0);
  const h1 = document.querySelector('h1');
  return JSON.stringify({
    title: document.title,
    h1: h1 ? h1.innerText : '',
    scroll_width: document.documentElement.scrollWidth,
    inner_width: innerWidth,
    figures,
  });
})()"#;

/// Everything the browser reported while the page loaded, in words.
#[derive(Default)]
struct Reports {
    /// Uncaught exceptions and console or log entries at level error.
    errors: Vec<String>,
    /// Requests, by URL.
    requests: Vec<String>,
}

fn listen(tab: &Tab) -> Result<Arc<Mutex<Reports>>, String> {
    let reports = Arc::new(Mutex::new(Reports::default()));
    let r = Arc::clone(&reports);
    tab.add_event_listener(Arc::new(move |event: &Event| {
        let mut r = r.lock().unwrap();
        match event {
            Event::RuntimeExceptionThrown(e) => {
                let d = &e.params.exception_details;
                let what = d.exception.as_ref().and_then(|x| x.description.clone()).unwrap_or_else(|| d.text.clone());
                r.errors.push(format!("uncaught exception at line {}: {what}", d.line_number + 1));
            }
            Event::RuntimeConsoleAPICalled(e) => {
                use Runtime::ConsoleAPICalledEventTypeOption as T;
                let kind = match e.params.Type {
                    T::Error => Some("error"),
                    T::Assert => Some("assert"),
                    _ => None,
                };
                if let Some(kind) = kind {
                    let args: Vec<String> = e
                        .params
                        .args
                        .iter()
                        .map(|a| {
                            a.value
                                .as_ref()
                                .map(|v| v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string()))
                                .or_else(|| a.description.clone())
                                .unwrap_or_default()
                        })
                        .collect();
                    r.errors.push(format!("console.{kind}: {}", args.join(" ")));
                }
            }
            Event::LogEntryAdded(e) => {
                let x = &e.params.entry;
                if x.level == Log::LogEntryLevel::Error {
                    r.errors.push(format!("{:?} error: {} {}", x.source, x.text, x.url.clone().unwrap_or_default()));
                }
            }
            Event::NetworkRequestWillBeSent(e) => r.requests.push(e.params.request.url.clone()),
            _ => {}
        }
    }))
    .map_err(|e| format!("listening: {e:#}"))?;
    tab.enable_runtime().map_err(|e| format!("Runtime.enable: {e:#}"))?;
    tab.enable_log().map_err(|e| format!("Log.enable: {e:#}"))?;
    tab.call_method(Network::Enable {
        max_total_buffer_size: None,
        max_resource_buffer_size: None,
        max_post_data_size: None,
        report_direct_socket_traffic: None,
        enable_durable_messages: None,
    })
    .map_err(|e| format!("Network.enable: {e:#}"))?;
    Ok(reports)
}

/// Wait until the tab shows `url`, loaded (`wait_until_navigated` polls far
/// more slowly than a page of ours loads).
fn loaded(tab: &Tab, url: &str) -> Result<(), String> {
    let t0 = Instant::now();
    loop {
        let v = tab
            .evaluate("document.readyState + ' ' + location.href", false)
            .map_err(|e| format!("loading {url}: {e:#}"))?;
        let state = v.value.as_ref().and_then(|v| v.as_str()).unwrap_or_default().to_string();
        if state == format!("complete {url}") {
            return Ok(());
        }
        if t0.elapsed() > Duration::from_secs(20) {
            return Err(format!("loading {url}: not loaded after 20 s ({state})"));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn layout(tab: &Tab) -> Result<Layout, String> {
    let v = tab.evaluate(LAYOUT_JS, false).map_err(|e| format!("laying out: {e:#}"))?;
    let json = v.value.as_ref().and_then(|v| v.as_str()).ok_or_else(|| format!("laying out failed: {v:?}"))?;
    serde_json::from_str(json).map_err(|e| format!("laying out: {e}: {json}"))
}

/// `file://` URL of a path.
pub fn file_url(path: &Path) -> String {
    let abs = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    let mut url = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => url.push(b as char),
            _ => url.push_str(&format!("%{b:02X}")),
        }
    }
    url
}

/// One tab that checks pages, one after another.
pub struct Checker {
    tab: Arc<Tab>,
    reports: Arc<Mutex<Reports>>,
}

impl Checker {
    /// A new tab of `browser`, listening to everything the pages it opens report.
    pub fn new(browser: &Browser) -> Result<Self, String> {
        let tab = browser.new_tab().map_err(|e| format!("a new tab: {e:#}"))?;
        let reports = listen(&tab)?;
        Ok(Self { tab, reports })
    }

    /// Open `page`, check it against `expect`, and write a full-page PNG to
    /// `screenshot`. `Ok` holds the problems found (none: the page passes);
    /// `Err` means the browser could not be driven at all.
    pub fn check(&self, page: &Path, expect: &Expect, screenshot: Option<&Path>) -> Result<Vec<String>, String> {
        let tab = &self.tab;
        *self.reports.lock().unwrap() = Reports::default();
        let url = file_url(page);
        tab.navigate_to(&url).map_err(|e| format!("opening {url}: {e:#}"))?;
        loaded(tab, &url)?;
        let lay = layout(tab)?;
        if let Some(path) = screenshot {
            let png = full_page_png(tab)?;
            std::fs::write(path, png).map_err(|e| format!("{}: {e}", path.display()))?;
        }

        let mut problems = Vec::new();
        if lay.title != expect.title {
            problems.push(format!("title `{}`, expected `{}`", lay.title, expect.title));
        }
        if !lay.h1.starts_with(expect.heading) {
            problems.push(format!("heading `{}`, expected it to begin `{}`", lay.h1, expect.heading));
        }
        if lay.scroll_width > lay.inner_width {
            problems.push(format!(
                "the page scrolls sideways: {} px wide in a {} px window",
                lay.scroll_width, lay.inner_width
            ));
        }
        problems.extend(figure_problems(&lay.figures, expect.figures));
        // The layout round trips came after every load event, and the
        // protocol delivers in order: whatever the page reported is in by now.
        let r = self.reports.lock().unwrap();
        problems.extend(r.errors.iter().cloned());
        let is_page = |u: &String| u.split('#').next() == Some(url.as_str());
        for req in r.requests.iter().filter(|u| !is_page(u)) {
            problems.push(format!("the page requested {req}; it must be self-contained"));
        }
        if !r.requests.iter().any(is_page) {
            problems.push(format!("the browser saw no request for the page itself ({url}): is the listener working?"));
        }
        Ok(problems)
    }
}

fn figure_problems(figures: &[Figure], expected: &[String]) -> Vec<String> {
    let mut problems = Vec::new();
    for label in expected {
        if !figures.iter().any(|f| f.tag == "svg" && &f.label == label) {
            problems.push(format!("no figure `{label}` in the rendered page"));
        }
    }
    for f in figures {
        let name = format!("<{}> `{}`", f.tag, f.label);
        if f.display == "none" || f.visibility != "visible" || f.opacity.parse::<f64>().map_or(true, |o| o == 0.0) {
            problems.push(format!(
                "{name} is hidden: display {}, visibility {}, opacity {}",
                f.display, f.visibility, f.opacity
            ));
        } else if !f.visible {
            problems.push(format!("{name} is hidden by an ancestor (checkVisibility is false)"));
        }
        if f.width < MIN_FIGURE_PX.0 || f.height < MIN_FIGURE_PX.1 {
            problems.push(format!(
                "{name} is {:.0} × {:.0} px, smaller than {:.0} × {:.0}",
                f.width, f.height, MIN_FIGURE_PX.0, MIN_FIGURE_PX.1
            ));
        }
        if f.visible && !f.in_viewport {
            problems.push(format!("{name} is not in the window after scrolling to it"));
        } else if f.visible && !f.on_top {
            problems.push(format!("{name} is covered by <{}>", f.hit));
        }
        if f.shapes < 10 {
            problems.push(format!("{name} draws {} shapes: an empty figure", f.shapes));
        }
    }
    problems
}

/// The whole page, not only the window, as PNG.
fn full_page_png(tab: &Tab) -> Result<Vec<u8>, String> {
    let size = tab
        .evaluate(
            "JSON.stringify([document.documentElement.scrollWidth, document.documentElement.scrollHeight])",
            false,
        )
        .map_err(|e| format!("page size: {e:#}"))?;
    let (w, h): (f64, f64) = size
        .value
        .as_ref()
        .and_then(|v| v.as_str())
        .and_then(|s| serde_json::from_str(s).ok())
        .ok_or_else(|| format!("page size: {size:?}"))?;
    let shot = tab
        .call_method(Page::CaptureScreenshot {
            format: Some(Page::CaptureScreenshotFormatOption::Png),
            quality: None,
            clip: Some(Page::Viewport { x: 0.0, y: 0.0, width: w, height: h, scale: 1.0 }),
            from_surface: Some(true),
            capture_beyond_viewport: Some(true),
            optimize_for_speed: None,
        })
        .map_err(|e| format!("screenshot: {e:#}"))?;
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.decode(shot.data).map_err(|e| format!("screenshot: {e}"))
}
