//! Test hosts in Linux network namespaces: one namespace per host, joined by veth pairs to a
//! bridge in the first host's namespace, addresses 198.18.0.N/24 (the range RFC 2544 reserves
//! for such tests). Nothing outside the namespaces is touched; every namespace (and with it
//! every link) is removed on drop, also when a test fails. Needs root (CAP_SYS_ADMIN) and
//! iproute2; [`Hosts::create`] says why when it cannot.

use std::process::Command;

/// The namespaces of one test.
pub struct Hosts {
    tag: String,
    names: Vec<String>,
    made: Vec<String>,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("`ip` (iproute2) cannot run: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "`ip {}`: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// Removes namespaces that earlier test runs left behind (their process is gone).
fn remove_stale() {
    let Ok(out) = Command::new("ip").args(["netns", "list"]).output() else {
        return;
    };
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let name = line.split_whitespace().next().unwrap_or_default();
        let Some(rest) = name.strip_prefix("vmst") else {
            continue;
        };
        let pid: Option<u32> = rest.split('-').next().and_then(|p| p.parse().ok());
        if pid.is_some_and(|p| !std::path::Path::new(&format!("/proc/{p}")).exists()) {
            let _ = ip(&["netns", "delete", name]);
        }
    }
}

impl Hosts {
    /// Hosts named `hosts` (the first is the hub with the bridge), addresses 198.18.0.1,
    /// .2, … in that order. Err: why namespaces cannot be made here (no privilege, no `ip`).
    pub fn create(hosts: &[&str]) -> Result<Hosts, String> {
        remove_stale();
        let tag = format!("{}", std::process::id());
        let mut h = Hosts {
            tag: tag.clone(),
            names: hosts.iter().map(|n| n.to_string()).collect(),
            made: Vec::new(),
        };
        for n in hosts {
            let ns = h.ns(n);
            ip(&["netns", "add", &ns])?;
            h.made.push(ns.clone());
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        }
        let hub = h.ns(hosts[0]);
        ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &hub, "addr", "add", "198.18.0.1/24", "dev", "br0"])?;
        ip(&["-n", &hub, "link", "set", "br0", "up"])?;
        for (i, n) in hosts.iter().enumerate().skip(1) {
            let ns = h.ns(n);
            let port = format!("h{i}");
            ip(&[
                "link", "add", &port, "netns", &hub, "type", "veth", "peer", "name", "eth0",
                "netns", &ns,
            ])?;
            ip(&["-n", &hub, "link", "set", &port, "master", "br0"])?;
            ip(&["-n", &hub, "link", "set", &port, "up"])?;
            let addr = format!("{}/24", Hosts::addr_of(i));
            ip(&["-n", &ns, "addr", "add", &addr, "dev", "eth0"])?;
            ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
        }
        Ok(h)
    }

    fn ns(&self, host: &str) -> String {
        format!("vmst{}-{host}", self.tag)
    }

    fn index(&self, host: &str) -> usize {
        self.names
            .iter()
            .position(|n| n == host)
            .expect("a host of this test")
    }

    fn addr_of(i: usize) -> String {
        format!("198.18.0.{}", i + 1)
    }

    /// The address of `host`.
    pub fn addr(&self, host: &str) -> String {
        Hosts::addr_of(self.index(host))
    }

    /// The command prefix that runs a program on `host`.
    pub fn exec(&self, host: &str) -> Vec<String> {
        vec!["ip".into(), "netns".into(), "exec".into(), self.ns(host)]
    }

    /// Cuts `host`'s link to the others (its port on the hub's bridge goes down).
    pub fn cut(&self, host: &str) -> Result<(), String> {
        let i = self.index(host);
        assert!(i > 0, "the hub's own link cannot be cut");
        ip(&[
            "-n",
            &self.ns(&self.names[0]),
            "link",
            "set",
            &format!("h{i}"),
            "down",
        ])
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.made.drain(..).rev() {
            if let Err(e) = ip(&["netns", "delete", &ns]) {
                eprintln!("removing namespace {ns}: {e}");
            }
        }
    }
}
