#!/usr/bin/env python3
"""Memory of `planet-tile serve` with thousands of keep-alive connections
that each fetched one large response (docs/server.md, "Memory").

Starts the server on a pyramid, opens N connections, and on each sends one
`/profile?...&n=10000` (about 1.8 MB of JSON) and reads the whole answer,
then one tile, keeping every connection open. Prints the server's resident
memory (VmRSS) before, after the profiles, and after every connection
fetched its tile, and /health's idle_buffer_bytes.

    bench/serve_memory.py PLANET_TILE PYRAMID [CONNECTIONS...]   (default 1000 2000 4000)

Compare two builds side by side by running it with each planet-tile.
"""
import json
import resource
import socket
import subprocess
import sys
import time


def rss_mb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


def read_reply(sock):
    """One HTTP/1.1 response framed by Content-Length; returns (status, headers, body)."""
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(65536)
        if not chunk:
            raise RuntimeError("connection closed")
        buf += chunk
    head, rest = buf.split(b"\r\n\r\n", 1)
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    headers = {}
    for line in lines[1:]:
        k, _, v = line.partition(":")
        headers[k.strip().lower()] = v.strip()
    n = int(headers.get("content-length", "0"))
    while len(rest) < n:
        chunk = sock.recv(1 << 20)
        if not chunk:
            raise RuntimeError("connection closed")
        rest += chunk
    return status, headers, rest[:n]


def get(sock, target):
    sock.sendall(f"GET {target} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
    return read_reply(sock)


def run(tool, pyramid, connections, port):
    server = subprocess.Popen(
        [tool, "serve", pyramid, "--port", str(port), "--threads", "2",
         "--max-connections", str(connections + 100), "--timeout", "600"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        for _ in range(100):
            try:
                s = socket.create_connection(("127.0.0.1", port))
                get(s, "/health")
                s.close()
                break
            except OSError:
                time.sleep(0.1)
        start = rss_mb(server.pid)
        socks = []
        profile = "/profile?from=-80,-170&to=80,170&n=10000"
        t0 = time.time()
        body_bytes = 0
        for _ in range(connections):
            s = socket.create_connection(("127.0.0.1", port))
            status, _, body = get(s, profile)
            assert status == 200, status
            body_bytes = len(body)
            socks.append(s)
        after_profiles = rss_mb(server.pid)
        tile = None
        for s in socks:
            if tile is None:
                _, _, meta = get(s, "/metadata")
                tmpl = json.loads(meta)["tiles"][0].split("?")[0]
                if "://" in tmpl:  # an absolute URL (servers before 0.2): its path
                    tmpl = "/" + tmpl.split("://", 1)[1].split("/", 1)[1]
                tile = tmpl.replace("{face}", "0").replace("{level}", "0") \
                    .replace("{x}", "0").replace("{y}", "0")
            status, _, _ = get(s, tile)
            assert status == 200, status
        after_tiles = rss_mb(server.pid)
        h = socks[0]
        status, _, health = get(h, "/health")
        j = json.loads(health)
        idle = j.get("connections", {}).get("idle_buffer_bytes", "n/a")
        seconds = time.time() - t0
        for s in socks:
            s.close()
        return start, after_profiles, after_tiles, idle, body_bytes, seconds
    finally:
        server.terminate()
        server.wait()


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        sys.exit(2)
    tool, pyramid = sys.argv[1], sys.argv[2]
    counts = [int(c) for c in sys.argv[3:]] or [1000, 2000, 4000]
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    print(f"{tool} on {pyramid}")
    print("| connections | profile bytes each | RSS at start MB | after the profiles MB "
          "| after a tile each MB | idle_buffer_bytes | seconds |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for i, n in enumerate(counts):
        start, prof, tiles, idle, body, secs = run(tool, pyramid, n, 18090 + i)
        print(f"| {n} | {body} | {start:.1f} | {prof:.1f} | {tiles:.1f} | {idle} | {secs:.0f} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
