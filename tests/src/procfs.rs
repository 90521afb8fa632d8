//! What Linux's /proc says about a process and its sockets: resident memory, threads, and the
//! datagrams a UDP socket dropped because its receive buffer was full. Counted quantities for
//! the attack tests (None off Linux).

/// Resident set size (kB) and thread count of a process.
pub fn status(pid: u32) -> Option<(u64, u64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |key: &str| {
        s.lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse::<u64>().ok())
    };
    Some((field("VmRSS:")?, field("Threads:")?))
}

/// CPU time (user + system, clock ticks) a process has used so far.
pub fn cpu_ticks(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

/// Datagrams dropped so far by the IPv4 UDP socket bound to this local port.
pub fn udp_drops(port: u16) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/net/udp").ok()?;
    let want = format!(":{port:04X}");
    s.lines().skip(1).find_map(|l| {
        let f: Vec<&str> = l.split_whitespace().collect();
        (f.get(1)?.ends_with(&want)).then(|| f.last()?.parse().ok())?
    })
}

/// Clock ticks per second of [`cpu_ticks`] (USER_HZ: 100 on every Linux build we run on).
pub fn clock_ticks_per_s() -> u64 {
    100
}
