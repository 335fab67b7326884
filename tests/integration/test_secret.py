"""Who may join: a wall whose client and tiles share a secret (--secret FILE).

1. Two real tiles and the client prove the secret to each other and play a
   path. While they do, impostors connect to the client claiming tile 1:
   one without the secret (a made-up proof), one with a wrong key, one that
   replays a proof made for another connection's challenge, and one that
   sends statistics before any proof. Each is refused with its reason
   logged, and the wall goes on with the proven tiles: every frame drawn by
   both, tile 1 never displaced, no tile missing.
2. A client that cannot prove it: a made-up client (this script) that sends
   kWelcome without a challenge, then one whose proof is wrong, is refused
   by a real tile, which logs why and keeps trying; and a tile without a
   secret refuses a client that asks for one.
3. A key file others may read is refused at start, naming the file."""

import hashlib
import hmac
import os
import socket
import struct
import subprocess
import time
from harness import *

MAGIC, VERSION = 0x41525354, 7
HELLO, STATS, TILE_PROOF, WELCOME, CAMERA, CHALLENGE, CLIENT_PROOF = 1, 2, 5, 16, 17, 19, 20


def frame(kind, payload):
    return struct.pack("<IHHI", MAGIC, VERSION, kind, len(payload)) + payload


def read_frame(sock, timeout=10):
    sock.settimeout(timeout)
    header = b""
    while len(header) < 12:
        chunk = sock.recv(12 - len(header))
        if not chunk:
            return None, None
        header += chunk
    _, _, kind, length = struct.unpack("<IHHI", header)
    payload = b""
    while len(payload) < length:
        chunk = sock.recv(length - len(payload))
        if not chunk:
            return None, None
        payload += chunk
    return kind, payload


def proof(key, label, tile, client_nonce, tile_nonce):
    return hmac.new(key, label + b"\0" + struct.pack("<I", tile) + client_nonce + tile_nonce, hashlib.sha256).digest()


def closed_by_peer(sock):
    """Whether the peer closes the connection within 5 s (what it sent before is read and dropped)."""
    sock.settimeout(5)
    try:
        while sock.recv(4096):
            pass
        return True
    except ConnectionResetError:
        return True
    except socket.timeout:
        return False


wall = config("wall_1x2_windows.json")
scene = ["--triangles", "50000", "--display", "headless"]
out = tmpdir("secret")
key_file = os.path.join(out, "wall.key")
with open(key_file, "w") as f:
    f.write("3f9c2a71d8e4b605c1aa9e07f3d2b8c46e5a1f0d9b7c3e28a4f6d1b9c0e7a253\n")
os.chmod(key_file, 0o600)
with open(key_file, "rb") as f:
    key = f.read()
hello_tile1 = frame(HELLO, struct.pack("<6I", 1, 2, 320, 256, 160, 128))

# 1. The real wall, and impostors.
port = free_port()
log_path = os.path.join(out, "client.log")
log = open(log_path, "w")
client = start_client(port, wall, out, "--path", config("paths/plant_orbit.path"), "--rate", "10", "--frames", "70", "--pace", "realtime",
                      "--secret", key_file, "--mosaic-every", "0", "--capture-last", log=log)
servers = start_servers(port, wall, 2, *scene, "--secret", key_file, "--capture-dir", out)


def impostor(make_proof):
    """Connects as tile 1, answers the challenge with make_proof(client_nonce); returns
    whether the client then closed the connection."""
    with socket.create_connection(("127.0.0.1", port)) as s:
        s.sendall(hello_tile1)
        kind, payload = read_frame(s)
        check(kind == CHALLENGE and len(payload) == 32, "the client challenges a tile that says hello")
        tile_nonce = os.urandom(32)
        s.sendall(frame(TILE_PROOF, struct.pack("<I", 1) + tile_nonce + make_proof(payload, tile_nonce)))
        return closed_by_peer(s)


time.sleep(1.5)  # the real tiles have joined and draw (the path lasts 7 s)
check(impostor(lambda nc, nt: os.urandom(32)), "an impostor without the secret is refused")
check(impostor(lambda nc, nt: proof(b"another wall's key, 32 bytes lng", b"tessera tile", 1, nc, nt)),
      "an impostor with a wrong key is refused")
# A proof made for one challenge, replayed on another connection.
with socket.create_connection(("127.0.0.1", port)) as first:
    first.sendall(hello_tile1)
    _, first_nonce = read_frame(first)
    recorded_tile_nonce = os.urandom(32)
    recorded = proof(key, b"tessera tile", 1, first_nonce, recorded_tile_nonce)
    check(impostor(lambda nc, nt: recorded), "a replayed handshake is refused")
with socket.create_connection(("127.0.0.1", port)) as s:
    s.sendall(hello_tile1)
    read_frame(s)
    # Well-formed statistics of tile 1's first frame (no back pass: back_pixels -1).
    stats = struct.pack("<IQQQII6f5I3Q3fqIIIf", 1, 0, 1, 0, 0, 0, *[0.0] * 6, *[0] * 5, *[0] * 3, *[0.0] * 3, -1, 0, 0,
                        0, 0.0)
    s.sendall(frame(STATS, stats))
    check(closed_by_peer(s), "a tile that sends statistics before its proof is refused")

status = wait(client, 300, "client")
log.close()
with open(log_path) as f:
    client_log = f.read()
print(client_log)
check(status == 0, "the wall played the whole path with its proven tiles")
check(wait(servers, 60, "servers") == 0, "servers exited")
check(client_log.count("its proof does not match this client's secret") == 3,
      "the made-up, wrong-key and replayed proofs were each refused, with the reason")
check("refused: kFrameStats before proving the shared secret" in client_log,
      "statistics before the proof were refused, with the reason")
summary = read_summary(out)
check(summary["frames_missing_tile"] == 0 and summary["tile_skew"] == 0 and summary["faults"]["outages"] == 0,
      "no frame lost a tile and the tiles agreed on every frame")
check("replaced by a new connection" not in client_log and "MISSING" not in client_log,
      "the real tile 1 was never displaced")

# 2. A made-up client against a real tile.
wall1 = config("desktop_1x1.json")
listener = socket.socket()
listener.bind(("127.0.0.1", 0))
listener.listen(4)
fake_port = listener.getsockname()[1]
server_log_path = os.path.join(out, "server.log")
server_log = open(server_log_path, "w")
server = start_servers(fake_port, wall1, 1, *scene, "--secret", key_file, log=server_log)
listener.settimeout(60)
conn, _ = listener.accept()
kind, _ = read_frame(conn, 60)
check(kind == HELLO, "the tile says hello")
conn.sendall(frame(WELCOME, struct.pack("<QI", 5, 1)))
check(closed_by_peer(conn), "the tile refuses a client that welcomes it without a proof")
conn, _ = listener.accept()
read_frame(conn, 60)
conn.sendall(frame(CHALLENGE, os.urandom(32)))
kind, payload = read_frame(conn)
check(kind == TILE_PROOF and len(payload) == 68, "the tile answers a challenge with its proof")
conn.sendall(frame(CLIENT_PROOF, os.urandom(32)) + frame(WELCOME, struct.pack("<QI", 5, 1)))
check(closed_by_peer(conn), "the tile refuses a client whose proof is wrong")
stop_group(server)
server.wait()
listener.close()
server_log.close()
with open(server_log_path) as f:
    text = f.read()
print(text)
check("before proving the shared secret" in text, "the tile logged why it refused the unproven client")
check("the client's proof does not match this server's secret" in text, "and why it refused the wrong proof")

# A tile without a secret, and a client that asks for one.
listener = socket.socket()
listener.bind(("127.0.0.1", 0))
listener.listen(1)
server_log = open(server_log_path, "w")
server = start_servers(listener.getsockname()[1], wall1, 1, *scene, log=server_log)
listener.settimeout(60)
conn, _ = listener.accept()
read_frame(conn, 60)
conn.sendall(frame(CHALLENGE, os.urandom(32)))
check(closed_by_peer(conn), "a tile without a secret refuses a client that asks for one")
stop_group(server)
server.wait()
server_log.close()
with open(server_log_path) as f:
    check("this server has none" in f.read(), "and says so")

# 3. A key others may read.
os.chmod(key_file, 0o644)
run = subprocess.run([os.path.join(BIN, "tessera-client"), "--wall", wall, "--port", "0", "--secret", key_file,
                      "--path", config("paths/plant_orbit.path"), "--out", out], capture_output=True, text=True)
print(run.stderr)
check(run.returncode != 0 and "readable by its group or others (mode 0644); chmod 600 it" in run.stderr,
      "the client refuses a key file others may read, naming it")
