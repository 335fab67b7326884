"""The wall recovers without restarting its servers:
  1. servers that connect late: the client starts first and waits for them;
  2. a client that receives garbage: a fake client sends bytes that are not
     the protocol; each server drops that connection with a logged reason and
     keeps running;
  3. a client that dies (SIGKILL) in the middle of a path, and a new client
     that takes over the same running servers and plays its path to the end."""

import os
import socket
import subprocess
import threading
import time
from harness import *

wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")
scene = ["--triangles", "20000"]

# 1. Late servers.
out = tmpdir("recovery_late")
port = free_port()
client = start_client(port, wall, out, "--path", path, "--frames", "20", "--connect-timeout", "120")
time.sleep(3)
check(client.poll() is None, "client waits for tiles that have not connected yet")
servers = start_servers(port, wall, 4, *scene)
check(wait(client, 300, "client") == 0, "client played its path once the late servers connected")
check(wait(servers, 60, "servers") == 0, "servers exited on the quit message")
check(not skewed_frames(read_stats(out), 4), "no skew with late servers")

# 2 and 3 run against one set of servers, which must survive both.
port = free_port()
log_path = os.path.join(tmpdir("recovery_servers"), "servers.log")
log = open(log_path, "w")
servers = start_servers(port, wall, 4, *scene, log=log)

# 2. A fake client that answers every connection with garbage.
listener = socket.socket()
listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
listener.bind(("127.0.0.1", port))
listener.listen(8)
listener.settimeout(60)
garbage_sent = 0
deadline = time.time() + 60
while garbage_sent < 4 and time.time() < deadline:
    conn, _ = listener.accept()
    conn.recv(4096)  # the tile's hello
    conn.sendall(b"GET / HTTP/1.0\r\n\r\n" * 4)
    time.sleep(0.1)
    conn.close()
    garbage_sent += 1
listener.close()
check(garbage_sent == 4, "garbage sent to all 4 tiles")
time.sleep(1)
check(servers.poll() is None, "servers still run after garbage from a client")

# 3. A client killed mid-path, then a new one.
out_a = tmpdir("recovery_client_a")
client_a = start_client(port, wall, out_a, "--path", path, "--frames", "300", "--keep-servers")
deadline = time.time() + 120
while time.time() < deadline:
    try:
        if len(read_stats(out_a)) >= 4 * 10:
            break
    except (FileNotFoundError, StopIteration):
        pass
    time.sleep(0.2)
client_a.kill()
client_a.wait()
check(len(read_stats(out_a)) >= 40, "first client drew at least 10 frames before it was killed")
check(servers.poll() is None, "servers survive the killed client")

out_b = tmpdir("recovery_client_b")
client_b = start_client(port, wall, out_b, "--path", path, "--frames", "30")
check(wait(client_b, 300, "second client") == 0, "a new client drives the same servers to the end of its path")
check(wait(servers, 60, "servers") == 0, "servers exited on the second client's quit message")
log.close()
rows = read_stats(out_b)
check(len(seqs_by_frame(rows)) >= 30, "second client saw all 30 frames")
check(not skewed_frames(rows, 4), "no skew after the client restart")
text = open(log_path).read()
check("protocol error" in text and "bad magic" in text, "servers logged why they dropped the garbage connection")
