//! Loading a scene in a child process the host can afford to lose.
//!
//! The in-process checks ([`super::guard`]) refuse every crafted-bytes
//! crash known, but composition itself can be made arbitrarily slow and
//! large across layers, and a thread cannot be stopped. So untrusted scenes
//! load in a **child process** under limits, and the loaded [`Scene`] comes
//! back over a pipe:
//! - the child is a loader executable: the `fragtex` command itself
//!   (hidden subcommand [`SUBCOMMAND`]) or, for C hosts, the
//!   `fragtex-scene-loader` installed beside libfragtex ([`find_loader`]);
//!   it is started with `posix_spawn` (no `fork` of the host: no inherited
//!   locks, no page-table copy of a large host);
//! - the child limits itself before reading anything ([`serve`]):
//!   `RLIMIT_AS` and `RLIMIT_DATA` to the memory limit, `RLIMIT_CPU` to the
//!   time limit plus one second, no core files, and on Linux it dies with
//!   its parent (`PR_SET_PDEATHSIG`);
//! - the parent waits at most the time limit (wall clock: a child blocked
//!   on I/O uses no CPU), then kills it;
//! - the reply on the child's stdout is one frame: `FTXS`, protocol
//!   [`PROTOCOL`] (u32 LE), the crate version (u32 LE length, bytes), the
//!   payload length (u64 LE), then postcard of `Result<Scene, String>`;
//!   stderr is kept (its last 16 KiB) for the error message of a crash.
//!
//! A crash, a limit or a bad reply is an error ([`LoadError`]); the host
//! goes on. The scene that comes back is checked for consistency (mesh
//! indices in range) before it is used.
//!
//! Trusted pipelines skip the cost (a process start, 2-6 ms on the example
//! scenes, see `docs/fuzzing.md`) with [`Isolation::InProcess`]; the
//! checks of [`super::guard`] still run, on a thread with a
//! [`LOAD_STACK_BYTES`] stack.

use std::ffi::OsString;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use super::Scene;
use super::guard::Limits;

/// The `fragtex` command's hidden subcommand that runs [`serve`].
pub const SUBCOMMAND: &str = "__load-scene";

/// Version of the parent-child frame.
pub const PROTOCOL: u32 = 1;

const MAGIC: &[u8; 4] = b"FTXS";
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Name of the loader executable C hosts use.
pub const LOADER_NAME: &str = "fragtex-scene-loader";

/// Stack of the thread an in-process load runs on: openusd recurses per
/// nesting level and per namespace level, and a host thread's stack may be
/// small. Reserved, not committed: only what the recursion touches counts.
pub const LOAD_STACK_BYTES: usize = 16 << 20;

/// Environment variable that turns isolation off (`off`, `0`, `no`,
/// `false`, `in-process`) for the CLI and the C ABI.
pub const ENV_ISOLATION: &str = "FRAGTEX_SCENE_ISOLATION";

/// Environment variable naming the loader executable for the C ABI.
pub const ENV_LOADER: &str = "FRAGTEX_SCENE_LOADER";

/// Where a scene is loaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Isolation {
    /// In a child process under limits (the default).
    #[default]
    Child,
    /// In this process, with the in-process checks only.
    InProcess,
}

/// The loader executable and the arguments before [`serve`]'s own.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loader {
    pub program: PathBuf,
    pub args: Vec<OsString>,
}

impl Loader {
    /// The running executable with [`SUBCOMMAND`] (the `fragtex` command).
    pub fn this_command() -> io::Result<Loader> {
        Ok(Loader {
            program: std::env::current_exe()?,
            args: vec![SUBCOMMAND.into()],
        })
    }

    /// A `fragtex-scene-loader` executable.
    pub fn executable(program: impl Into<PathBuf>) -> Loader {
        Loader {
            program: program.into(),
            args: Vec::new(),
        }
    }
}

/// How to load a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    pub isolation: Isolation,
    /// The child's address-space and data limit, bytes.
    pub memory_limit: u64,
    /// Wall-clock limit of the child; its CPU limit is one second more.
    pub time_limit: Duration,
    /// The loader executable ([`Isolation::Child`] needs one).
    pub loader: Option<Loader>,
    /// Bounds of the in-process checks (in the child too).
    pub limits: Limits,
    /// USD time code attributes are read at (`None`: the stage's
    /// `startTimeCode`, else the earliest samples; [`super::usd::load_at`]).
    pub time: Option<f64>,
}

impl Default for LoadOptions {
    /// Isolated, [`default_memory_limit`], 120 s, no loader chosen yet.
    fn default() -> Self {
        LoadOptions {
            isolation: Isolation::Child,
            memory_limit: default_memory_limit(),
            time_limit: Duration::from_secs(120),
            loader: None,
            limits: Limits::default(),
            time: None,
        }
    }
}

impl LoadOptions {
    /// In-process loading if [`ENV_ISOLATION`] says so.
    pub fn with_env(mut self) -> Self {
        if isolation_off_in_env() {
            self.isolation = Isolation::InProcess;
        }
        self
    }
}

/// Whether [`ENV_ISOLATION`] turns isolation off.
pub fn isolation_off_in_env() -> bool {
    std::env::var(ENV_ISOLATION).is_ok_and(|v| {
        matches!(
            v.trim().to_ascii_lowercase().as_str(),
            "off" | "0" | "no" | "false" | "in-process"
        )
    })
}

/// 4 GiB, or three quarters of physical memory if that is less.
pub fn default_memory_limit() -> u64 {
    const CAP: u64 = 4 << 30;
    physical_memory().map_or(CAP, |m| CAP.min(m / 4 * 3))
}

#[cfg(unix)]
fn physical_memory() -> Option<u64> {
    // SAFETY: sysconf has no preconditions.
    let (pages, size) = unsafe {
        (
            libc::sysconf(libc::_SC_PHYS_PAGES),
            libc::sysconf(libc::_SC_PAGESIZE),
        )
    };
    (pages > 0 && size > 0).then(|| pages as u64 * size as u64)
}

#[cfg(not(unix))]
fn physical_memory() -> Option<u64> {
    None
}

/// Why a load failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LoadError {
    /// The file cannot be read (missing, not a regular file, no access).
    Io(String),
    /// The file is not a scene the loader can use (refused by the checks,
    /// malformed, no camera, or the loader crashed on it).
    Scene(String),
    /// The load went over its time or memory limit.
    Limit(String),
    /// The isolated loader could not be found or started, or answered
    /// with something else than a scene.
    Loader(String),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Io(m) | LoadError::Scene(m) | LoadError::Limit(m) | LoadError::Loader(m) => {
                f.write_str(m)
            }
        }
    }
}

impl std::error::Error for LoadError {}

impl From<LoadError> for String {
    fn from(e: LoadError) -> String {
        e.to_string()
    }
}

/// Load a USD scene as `opts` says: in a child process under limits
/// ([`Isolation::Child`]) or in this process. Never aborts, hangs past the
/// time limit or panics on any file.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Scene, LoadError> {
    let meta =
        std::fs::metadata(path).map_err(|e| LoadError::Io(format!("{}: {e}", path.display())))?;
    if !meta.is_file() {
        return Err(LoadError::Io(format!(
            "{}: not a regular file",
            path.display()
        )));
    }
    match opts.isolation {
        Isolation::InProcess => load_in_process(path, opts.time, &opts.limits).map_err(scene_error),
        Isolation::Child => {
            let loader = opts.loader.as_ref().ok_or_else(|| {
                LoadError::Loader(format!(
                    "{}: no isolated scene loader given (set {ENV_LOADER}, or load in-process)",
                    path.display()
                ))
            })?;
            load_in_child(path, opts, loader)
        }
    }
}

/// [`super::usd::load_with`] on a thread with a [`LOAD_STACK_BYTES`]
/// stack.
pub fn load_in_process(path: &Path, time: Option<f64>, limits: &Limits) -> Result<Scene, String> {
    let (p, l) = (path.to_path_buf(), *limits);
    std::thread::Builder::new()
        .name("fragtex-scene-load".into())
        .stack_size(LOAD_STACK_BYTES)
        .spawn(move || super::usd::load_with(&p, time, &l))
        .map_err(|e| format!("{}: cannot start the loading thread: {e}", path.display()))?
        .join()
        .unwrap_or_else(|_| Err(format!("{}: the scene loader panicked", path.display())))
}

/// Find the `fragtex-scene-loader` executable, in this order: `explicit`;
/// the [`ENV_LOADER`] environment variable; beside `library` (the file the
/// calling code was loaded from), then in `../libexec/fragtex/` from it;
/// the directory `install.sh` compiled in (`FRAGTEX_LIBEXECDIR` at build
/// time). `PATH` is never searched.
pub fn find_loader(explicit: Option<&Path>, library: Option<&Path>) -> Result<Loader, String> {
    if let Some(p) = explicit {
        return Ok(Loader::executable(p));
    }
    if let Some(p) = std::env::var_os(ENV_LOADER).filter(|p| !p.is_empty()) {
        return Ok(Loader::executable(p));
    }
    let mut tried = Vec::new();
    if let Some(dir) = library.and_then(Path::parent) {
        tried.push(dir.join(LOADER_NAME));
        tried.push(dir.join("../libexec/fragtex").join(LOADER_NAME));
    }
    if let Some(dir) = option_env!("FRAGTEX_LIBEXECDIR") {
        tried.push(Path::new(dir).join(LOADER_NAME));
    }
    match tried.iter().find(|p| p.is_file()) {
        Some(p) => Ok(Loader::executable(p)),
        None => Err(format!(
            "the isolated scene loader {LOADER_NAME} was not found (looked in: {}); install it beside libfragtex (ffi/install.sh), set {ENV_LOADER}, or load trusted scenes in-process",
            if tried.is_empty() {
                "nowhere".to_string()
            } else {
                tried
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        )),
    }
}

fn load_in_child(path: &Path, opts: &LoadOptions, loader: &Loader) -> Result<Scene, LoadError> {
    let secs = opts.time_limit.as_secs_f64();
    let l = &opts.limits;
    let mut cmd = Command::new(&loader.program);
    cmd.args(&loader.args)
        .arg("--memory")
        .arg(opts.memory_limit.to_string())
        .arg("--seconds")
        .arg(opts.time_limit.as_secs().saturating_add(1).to_string())
        .arg("--limits")
        .arg(format!(
            "{},{},{},{}",
            l.max_depth, l.max_nesting, l.max_nodes, l.max_layer_bytes
        ))
        .args(
            opts.time
                .map(|t| ["--time".into(), format!("{t:e}")])
                .into_iter()
                .flatten(),
        )
        .arg("--")
        .arg(path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let start = Instant::now();
    let mut child = cmd.spawn().map_err(|e| {
        LoadError::Loader(format!(
            "{}: cannot start the isolated scene loader {}: {e}",
            path.display(),
            loader.program.display()
        ))
    })?;
    let (Some(out), Some(err)) = (child.stdout.take(), child.stderr.take()) else {
        kill(&mut child);
        return Err(LoadError::Loader("the loader's pipes are missing".into()));
    };
    let cap = opts.memory_limit;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(read_frame(out, cap));
    });
    let stderr = std::thread::spawn(move || tail(err, 16 << 10));
    let frame = match rx.recv_timeout(opts.time_limit) {
        Ok(f) => f,
        Err(_) => {
            kill(&mut child);
            let _ = stderr.join();
            return Err(LoadError::Limit(format!(
                "{}: loading took longer than the {secs} s time limit; the loader was stopped",
                path.display()
            )));
        }
    };
    let deadline = start + opts.time_limit;
    let status = wait_until(&mut child, deadline);
    let log = stderr.join().unwrap_or_default();
    match frame {
        Ok(payload) => {
            let r: Result<Scene, String> = postcard::from_bytes(&payload).map_err(|e| {
                LoadError::Loader(format!(
                    "{}: the loader's reply does not decode: {e}",
                    path.display()
                ))
            })?;
            let scene = r.map_err(scene_error)?;
            check_scene(&scene).map_err(|e| {
                LoadError::Loader(format!(
                    "{}: the loader's scene is inconsistent: {e}",
                    path.display()
                ))
            })?;
            Ok(scene)
        }
        Err(e) => Err(failure(path, status, &log, e, opts)),
    }
}

/// A loader's error message as a [`LoadError`]: memory the checks or the
/// loading thread could not have is the memory limit's doing.
fn scene_error(msg: String) -> LoadError {
    if msg.contains("cannot allocate") || msg.contains("cannot start the loading thread") {
        LoadError::Limit(format!("{msg} (over the memory limit)"))
    } else {
        LoadError::Scene(msg)
    }
}

/// The error for a child that gave no reply: how it ended, and its stderr.
fn failure(
    path: &Path,
    status: Option<io::Result<ExitStatus>>,
    log: &str,
    frame: String,
    opts: &LoadOptions,
) -> LoadError {
    let p = path.display();
    // the line that says what happened: an allocation failure or a panic
    // message, else the last line
    let lines = || log.lines().map(str::trim).filter(|l| !l.is_empty());
    let last = lines()
        .find(|l| l.contains("memory allocation of") || l.contains("panicked at"))
        .or_else(|| lines().next_back())
        .unwrap_or("");
    let last: String = last.chars().take(400).collect();
    let mib = opts.memory_limit >> 20;
    if log.contains("memory allocation of") {
        return LoadError::Limit(format!(
            "{p}: loading needs more than the {mib} MiB memory limit ({last})"
        ));
    }
    let status = match status {
        Some(Ok(s)) => s,
        None => {
            return LoadError::Limit(format!(
                "{p}: the loader did not exit within the time limit"
            ));
        }
        // a host that reaps every child (SIGCHLD ignored) takes the status
        Some(Err(e)) => {
            return LoadError::Scene(format!(
                "{p}: the isolated loader exited without a reply ({frame}; {e})"
            ));
        }
    };
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        match status.signal() {
            Some(libc::SIGXCPU) => {
                return LoadError::Limit(format!(
                    "{p}: loading used more than the {} s CPU time limit",
                    opts.time_limit.as_secs() + 1
                ));
            }
            Some(libc::SIGKILL) => {
                return LoadError::Limit(format!(
                    "{p}: the loader was killed (SIGKILL: out of memory?)"
                ));
            }
            Some(sig) => {
                let what = if log.contains("has overflowed its stack") {
                    "overflowed its stack".to_string()
                } else {
                    format!("crashed (signal {sig})")
                };
                return LoadError::Scene(format!(
                    "{p}: the USD reader {what} on this file{}",
                    if last.is_empty() {
                        String::new()
                    } else {
                        format!(": {last}")
                    }
                ));
            }
            None => {}
        }
    }
    LoadError::Loader(format!(
        "{p}: the isolated loader exited with {status} without a reply ({frame}){}",
        if last.is_empty() {
            String::new()
        } else {
            format!(": {last}")
        }
    ))
}

fn kill(child: &mut Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// The child's exit status, waiting until `deadline` (then killing it:
/// `None`). `Some(Err)` when the status cannot be had (reaped by the host).
fn wait_until(child: &mut Child, deadline: Instant) -> Option<io::Result<ExitStatus>> {
    let mut nap = Duration::from_micros(200);
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return Some(Ok(s)),
            Ok(None) if Instant::now() >= deadline => {
                kill(child);
                return None;
            }
            Ok(None) => {
                std::thread::sleep(nap);
                nap = (nap * 2).min(Duration::from_millis(20));
            }
            Err(e) => return Some(Err(e)),
        }
    }
}

/// The last `max` bytes of a stream, as text.
fn tail(mut r: impl Read, max: usize) -> String {
    let mut keep: Vec<u8> = Vec::new();
    let mut buf = [0u8; 8192];
    loop {
        match r.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => {
                keep.extend_from_slice(&buf[..n]);
                if keep.len() > 2 * max {
                    keep.drain(..keep.len() - max);
                }
            }
        }
    }
    if keep.len() > max {
        keep.drain(..keep.len() - max);
    }
    String::from_utf8_lossy(&keep).into_owned()
}

/// Read one reply frame; the payload may not exceed `cap` bytes.
fn read_frame(mut r: impl Read, cap: u64) -> Result<Vec<u8>, String> {
    let mut head = [0u8; 8];
    r.read_exact(&mut head)
        .map_err(|_| "no reply".to_string())?;
    if &head[..4] != MAGIC {
        return Err("the reply is not a fragtex scene frame".into());
    }
    let protocol = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
    let mut n = [0u8; 4];
    r.read_exact(&mut n).map_err(|e| e.to_string())?;
    let n = u32::from_le_bytes(n).min(256) as usize;
    let mut v = vec![0u8; n];
    r.read_exact(&mut v).map_err(|e| e.to_string())?;
    let version = String::from_utf8_lossy(&v);
    if protocol != PROTOCOL || version != VERSION {
        return Err(format!(
            "the loader is fragtex {version} (protocol {protocol}), this library {VERSION} (protocol {PROTOCOL})"
        ));
    }
    let mut len = [0u8; 8];
    r.read_exact(&mut len).map_err(|e| e.to_string())?;
    let len = u64::from_le_bytes(len);
    if len > cap {
        return Err(format!(
            "a {len}-byte reply is larger than the memory limit"
        ));
    }
    let mut payload = Vec::new();
    payload
        .try_reserve_exact(len as usize)
        .map_err(|_| format!("cannot allocate the {len}-byte reply"))?;
    r.take(len)
        .read_to_end(&mut payload)
        .map_err(|e| e.to_string())?;
    if payload.len() as u64 != len {
        return Err(format!(
            "the reply ends after {} of {len} bytes",
            payload.len()
        ));
    }
    Ok(payload)
}

/// What the renderer relies on: mesh indices inside their arrays, one
/// `st` triple and one chart per triangle.
pub fn check_scene(s: &Scene) -> Result<(), String> {
    for p in &s.prims {
        if let super::Shape::Mesh(m) = &p.shape {
            let n = m.points.len();
            if m.triangles.iter().flatten().any(|&i| i as usize >= n) {
                return Err(format!("{}: a triangle index is out of range", p.path));
            }
            if m.st
                .as_ref()
                .is_some_and(|st| st.len() != m.triangles.len())
                || m.charts.len() != m.triangles.len()
            {
                return Err(format!("{}: per-triangle arrays differ in length", p.path));
            }
        }
    }
    Ok(())
}

/// The child's side: `--memory BYTES --seconds S --limits D,N,NODES,BYTES
/// [--time T] -- PATH`. Limits itself, loads the scene in-process (the checks run
/// here too), writes the reply frame to stdout. Exit status 0 when a frame
/// was written (the scene or the loader's error), 2 on bad arguments.
pub fn serve(args: &[OsString]) -> ExitCode {
    let parsed = match parse_args(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{LOADER_NAME}: {e}");
            eprintln!(
                "usage: {LOADER_NAME} --memory BYTES --seconds S --limits DEPTH,NESTING,NODES,BYTES [--time T] -- SCENE"
            );
            return ExitCode::from(2);
        }
    };
    if let Err(e) = limit_self(parsed.memory, parsed.seconds) {
        eprintln!("{LOADER_NAME}: cannot set limits: {e}");
        return ExitCode::from(2);
    }
    let r = load_in_process(&parsed.path, parsed.time, &parsed.limits);
    let payload = postcard::to_allocvec(&r).or_else(|e| {
        postcard::to_allocvec(&Err::<Scene, String>(format!(
            "{}: the scene cannot be encoded: {e}",
            parsed.path.display()
        )))
    });
    let Ok(payload) = payload else {
        eprintln!("{LOADER_NAME}: cannot encode the reply");
        return ExitCode::from(1);
    };
    let mut frame = Vec::with_capacity(payload.len() + 32);
    frame.extend_from_slice(MAGIC);
    frame.extend_from_slice(&PROTOCOL.to_le_bytes());
    frame.extend_from_slice(&(VERSION.len() as u32).to_le_bytes());
    frame.extend_from_slice(VERSION.as_bytes());
    frame.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    let mut out = io::stdout().lock();
    let ok = out
        .write_all(&frame)
        .and_then(|()| out.write_all(&payload))
        .and_then(|()| out.flush());
    if ok.is_err() {
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

struct Args {
    memory: u64,
    seconds: u64,
    limits: Limits,
    time: Option<f64>,
    path: PathBuf,
}

fn parse_args(args: &[OsString]) -> Result<Args, String> {
    let mut memory = None;
    let mut seconds = None;
    let mut limits = None;
    let mut time = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .and_then(|v| v.to_str())
                .ok_or_else(|| format!("{} needs a value", a.to_string_lossy()))
        };
        match a.to_str() {
            Some("--memory") => memory = Some(value()?.parse::<u64>().map_err(|e| e.to_string())?),
            Some("--seconds") => {
                seconds = Some(value()?.parse::<u64>().map_err(|e| e.to_string())?)
            }
            // `{:e}` of an f64 reads back exactly
            Some("--time") => time = Some(value()?.parse::<f64>().map_err(|e| e.to_string())?),
            Some("--limits") => {
                let v: Vec<u64> = value()?
                    .split(',')
                    .map(|x| x.parse::<u64>().map_err(|e| e.to_string()))
                    .collect::<Result<_, _>>()?;
                let [d, n, nodes, bytes] = v[..] else {
                    return Err("--limits needs four numbers".into());
                };
                limits = Some(Limits {
                    max_depth: d as usize,
                    max_nesting: n as usize,
                    max_nodes: nodes,
                    max_layer_bytes: bytes,
                });
            }
            Some("--") => {
                let path = it.next().ok_or("no scene path")?;
                if it.next().is_some() {
                    return Err("one scene path only".into());
                }
                return Ok(Args {
                    memory: memory.ok_or("no --memory")?,
                    seconds: seconds.ok_or("no --seconds")?,
                    limits: limits.ok_or("no --limits")?,
                    time,
                    path: PathBuf::from(path),
                });
            }
            _ => return Err(format!("unknown argument {}", a.to_string_lossy())),
        }
    }
    Err("no scene path (after --)".into())
}

/// Memory, CPU and core-file limits on this process, and death with the
/// parent (Linux).
#[cfg(unix)]
fn limit_self(memory: u64, seconds: u64) -> io::Result<()> {
    let set = |res, soft: u64, hard: u64| {
        let l = libc::rlimit {
            rlim_cur: soft as libc::rlim_t,
            rlim_max: hard as libc::rlim_t,
        };
        // SAFETY: a valid resource and a pointer to a live rlimit.
        if unsafe { libc::setrlimit(res, &l) } != 0 {
            return Err(io::Error::last_os_error());
        }
        Ok(())
    };
    set(libc::RLIMIT_CORE, 0, 0)?;
    if memory > 0 {
        set(libc::RLIMIT_AS, memory, memory)?;
        set(libc::RLIMIT_DATA, memory, memory)?;
    }
    if seconds > 0 {
        set(libc::RLIMIT_CPU, seconds, seconds + 1)?;
    }
    #[cfg(target_os = "linux")]
    {
        // a parent that dies before this call leaves the child to its own
        // CPU limit
        // SAFETY: prctl with PR_SET_PDEATHSIG takes a signal number.
        unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) };
    }
    Ok(())
}

#[cfg(not(unix))]
fn limit_self(_memory: u64, _seconds: u64) -> io::Result<()> {
    Err(io::Error::other(
        "process limits need a Unix system; load in-process instead",
    ))
}
