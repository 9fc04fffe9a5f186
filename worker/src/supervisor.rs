//! Child processes of one host, supervised: `vms local` starts the service's roles as
//! processes of the same binary, and the end-to-end tests start clusters the same way. Each
//! child has a name and a log file; dropping the supervisor stops every child still up
//! (SIGTERM, then SIGKILL after a grace period), so no process outlives its parent's run.

use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long [`Children`]' drop waits for a SIGTERMed child before it kills it.
pub const DROP_GRACE: Duration = Duration::from_secs(10);

/// Named child processes.
#[derive(Debug, Default)]
pub struct Children(Vec<(String, Child)>);

impl Children {
    /// Starts `cmd` as child `name`, stdin closed, stdout and stderr appended to `log`.
    pub fn spawn(&mut self, name: &str, mut cmd: Command, log: &Path) -> std::io::Result<()> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)?;
        let child = cmd
            .stdin(Stdio::null())
            .stdout(file.try_clone()?)
            .stderr(file)
            .spawn()?;
        self.0.push((name.to_string(), child));
        Ok(())
    }

    /// Sends `signal` to child `name` and waits for it (it is no longer supervised); its exit
    /// status, or None when there is no such child.
    pub fn signal(&mut self, name: &str, signal: i32) -> Option<ExitStatus> {
        let i = self.0.iter().position(|(n, _)| n == name)?;
        let (_, mut c) = self.0.remove(i);
        // SAFETY: kill(2) on our own child's pid, which we have not reaped yet.
        unsafe { libc::kill(c.id() as i32, signal) };
        c.wait().ok()
    }

    /// Whether child `name` still runs.
    pub fn running(&mut self, name: &str) -> bool {
        self.0
            .iter_mut()
            .find(|(n, _)| n == name)
            .is_some_and(|(_, c)| c.try_wait().ok().flatten().is_none())
    }

    /// A child that exited (its name and status), if any.
    pub fn exited(&mut self) -> Option<(String, ExitStatus)> {
        self.0
            .iter_mut()
            .find_map(|(n, c)| c.try_wait().ok().flatten().map(|s| (n.clone(), s)))
    }

    /// SIGTERM to every child, then waits (SIGKILL to whoever is still up after `grace`).
    pub fn stop(&mut self, grace: Duration) {
        for (_, c) in &self.0 {
            // SAFETY: kill(2) on our own child's pid, which we have not reaped yet.
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        }
        let t0 = Instant::now();
        for (name, c) in &mut self.0 {
            loop {
                match c.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if t0.elapsed() < grace => {
                        std::thread::sleep(Duration::from_millis(50))
                    }
                    _ => {
                        tracing::warn!("{name} did not stop in {grace:?}: killing it");
                        let _ = c.kill();
                        let _ = c.wait();
                        break;
                    }
                }
            }
        }
        self.0.clear();
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.stop(DROP_GRACE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn children_are_logged_signalled_and_stopped() {
        let dir = tempfile::tempdir().unwrap();
        let mut c = Children::default();
        let mut echo = Command::new("sh");
        echo.args(["-c", "echo hello"]);
        c.spawn("echo", echo, &dir.path().join("echo.log")).unwrap();
        let mut sleep = Command::new("sleep");
        sleep.arg("30");
        c.spawn("sleep", sleep, &dir.path().join("sleep.log"))
            .unwrap();
        let t0 = Instant::now();
        let (name, status) = loop {
            if let Some(e) = c.exited() {
                break e;
            }
            assert!(t0.elapsed() < Duration::from_secs(10));
            std::thread::sleep(Duration::from_millis(20));
        };
        assert_eq!(name, "echo");
        assert!(status.success());
        let log = std::fs::read_to_string(dir.path().join("echo.log")).unwrap();
        assert_eq!(log.trim(), "hello");
        assert!(c.running("sleep"));
        assert!(c.signal("nobody", libc::SIGTERM).is_none());
        let t0 = Instant::now();
        c.stop(Duration::from_secs(5));
        // SIGTERM ended `sleep 30` at once, not the grace period or the sleep.
        assert!(t0.elapsed() < Duration::from_secs(5));
        assert!(!c.running("sleep"));
    }
}
