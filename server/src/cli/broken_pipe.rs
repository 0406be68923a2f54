//! A command piped into `head` ends quietly when its reader goes away, as Unix tools do, instead
//! of panicking in `println!` (Rust starts with SIGPIPE ignored). The server and
//! `servoarena-bench bench-http`, which write to sockets, keep it ignored: a client that
//! disconnects must not end them.

/// Restores SIGPIPE's default action, ending the process, for a command that only prints.
pub fn end_on_broken_pipe() {
    #[cfg(target_os = "linux")]
    {
        const SIGPIPE: std::ffi::c_int = 13;
        const SIG_DFL: usize = 0;
        unsafe extern "C" {
            fn signal(signum: std::ffi::c_int, handler: usize) -> usize;
        }
        // SAFETY: sets the default disposition of one signal; no handler of ours runs.
        unsafe {
            signal(SIGPIPE, SIG_DFL);
        }
    }
}
