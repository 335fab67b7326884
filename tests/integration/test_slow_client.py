"""Thumbnails never block a render loop: a client written here in Python
speaks the protocol (hello, welcome, cameras) but stops reading for 4 s while
it streams cameras. The servers keep drawing the new cameras all that time
(their statistics, read afterwards, cover the frames drawn while nobody read)
and drop the thumbnails the link had no room for instead of queueing them.
Also checks the frame-rate cap: with --max-fps 10 no frame is shorter than
the 100 ms budget (a lower bound: the cap sleeps)."""

import math
import os
import select
import socket
import struct
import time
from harness import *

MAGIC, VERSION = 0x41525354, 7  # common/protocol.h kProtocolVersion
HELLO, STATS, THUMB, WELCOME, CAMERA, CONTROL = 1, 2, 3, 16, 17, 18


def frame(kind, payload):
    return struct.pack("<IHHI", MAGIC, VERSION, kind, len(payload)) + payload


def camera(seq, t):
    eye = (150 * math.cos(t), 150 * math.sin(t), 60.0)
    # Look at the origin: a unit quaternion from a look-at basis is not needed
    # here; a rotation about Z by t + 90 degrees, then tilted, keeps it valid.
    yaw = t + math.pi / 2
    pitch = math.radians(70)
    cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    w, x, y, z = cy * cp, cy * sp, sy * sp, sy * cp
    # No tracked head: its six f32 fields are zero.
    return frame(CAMERA, struct.pack("<QI3d4d3d6f", seq, 0, *eye, w, x, y, z, math.radians(50), 0.1, 5000.0, *[0.0] * 6))


class Reader:
    def __init__(self, sock):
        self.sock, self.buf, self.frames = sock, b"", []

    def pump(self):
        while select.select([self.sock], [], [], 0)[0]:
            data = self.sock.recv(1 << 20)
            if not data:
                return
            self.buf += data
        while len(self.buf) >= 12:
            magic, version, kind, length = struct.unpack_from("<IHHI", self.buf)
            if magic != MAGIC or version != VERSION:
                fail("server sent a bad frame header")
            if len(self.buf) < 12 + length:
                break
            self.frames.append((kind, self.buf[12:12 + length]))
            self.buf = self.buf[12 + length:]


wall = config("wall_2x2_small.json")
out = tmpdir("slow_client")
port = free_port()
listener = socket.socket()
listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
# A small receive buffer, so that an unread link fills up quickly. Set on the
# listener, before the handshake: shrinking it on an open connection can stall
# the TCP window for good.
listener.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8192)
listener.bind(("127.0.0.1", port))
listener.listen(8)
log_path = os.path.join(out, "servers.log")
log = open(log_path, "w")
servers = start_servers(port, wall, 4, "--triangles", "20000", "--thumb-factor", "1", "--max-fps", "10",
                        log=log)

tiles = {}
listener.settimeout(120)
while len(tiles) < 4:
    conn, _ = listener.accept()
    r = Reader(conn)
    while not r.frames:
        r.pump()
        time.sleep(0.01)
    kind, payload = r.frames.pop(0)
    check(kind == HELLO, "first frame from a tile is its hello")
    tile = struct.unpack_from("<I", payload)[0]
    tiles[tile] = r
    conn.sendall(frame(WELCOME, struct.pack("<QI", 42, 4)))

seq = 0
start = time.time()
while time.time() - start < 4.0:  # stream cameras, read nothing
    seq += 1
    for r in tiles.values():
        r.sock.sendall(camera(seq, seq * 0.01))
    time.sleep(0.02)
last = seq
deadline = time.time() + 60
stats = {t: [] for t in tiles}
while time.time() < deadline:
    for t, r in tiles.items():
        r.pump()
        for kind, payload in r.frames:
            if kind == STATS:
                s = struct.unpack_from("<IQQQII6f", payload)
                stats[t].append({"frame": s[1], "seq": s[2], "frame_ms": s[11]})
        r.frames.clear()
    if all(rows and rows[-1]["seq"] == last for rows in stats.values()):
        break
    time.sleep(0.05)
for r in tiles.values():
    r.sock.sendall(frame(CONTROL, struct.pack("<IQ", 1, 0)))
check(wait(servers, 60, "servers") == 0, "servers quit")
log.close()

for t, rows in sorted(stats.items()):
    print("tile %d: %d frames reported, last seq %d of %d" % (t, len(rows), rows[-1]["seq"] if rows else 0, last))
check(all(rows and rows[-1]["seq"] == last for rows in stats.values()), "every tile drew the last camera")
check(all(len(rows) >= 20 for rows in stats.values()),
      "every tile kept drawing while the client read nothing (>= 20 frames in 4 s at the 10 fps cap)")
shortest = min(r["frame_ms"] for rows in stats.values() for r in rows[1:])
print("shortest frame under --max-fps 10: %.1f ms" % shortest)
check(shortest >= 99.0, "the frame-rate cap holds every frame to at least 100 ms")
text = open(log_path).read()
print(text)
dropped = [int(line.split("dropped ")[1].split()[0].rstrip(",")) for line in text.splitlines() if "dropped " in line]
check(len(dropped) == 4 and sum(dropped) > 0, "thumbnails were dropped, not queued, while the client did not read")
