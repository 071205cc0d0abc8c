#!/usr/bin/env python3
"""Writes the binary inputs that are awkward to type: the fuzz seeds under fuzz/seeds/ and
the binary cases of the malformed-input corpus (crates/proof-cli/tests/corpus/). Run from
the repository root: `python3 fuzz/make_inputs.py`. Deterministic; the outputs are committed."""

import base64
import json
import os
import random
import struct

SEEDS = "fuzz/seeds"
CORPUS = "crates/proof-cli/tests/corpus"


def write(path, data):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# --- glTF --------------------------------------------------------------------------------

def triangle_bin():
    out = b""
    for p in [(0, 0, 0), (1, 0, 0), (0, 1, 0)]:
        out += struct.pack("<3f", *p)
    for _ in range(3):
        out += struct.pack("<3f", 0, 0, 1)
    out += struct.pack("<3H", 0, 1, 2) + b"\0\0"
    return out  # 80 bytes


def document(uri=None, accessors=None, extra=None):
    buffer = {"byteLength": 80}
    if uri is not None:
        buffer["uri"] = uri
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [1], "translation": [1, 0, 0]}, {"mesh": 0, "scale": [2, 2, 2]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 0.75]}}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0},
            {"attributes": {"POSITION": 0}, "mode": 0},
        ]}],
        "accessors": accessors or [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36},
            {"buffer": 0, "byteOffset": 72, "byteLength": 6},
        ],
        "buffers": [buffer],
    }
    if extra:
        doc.update(extra)
    return json.dumps(doc, indent=1)


def glb(js, bin_):
    j = js.encode()
    j += b" " * (-len(j) % 4)
    b = bin_ + b"\0" * (-len(bin_) % 4)
    total = 12 + 8 + len(j) + 8 + len(b)
    return (b"glTF" + struct.pack("<II", 2, total)
            + struct.pack("<I", len(j)) + b"JSON" + j
            + struct.pack("<I", len(b)) + b"BIN\0" + b)


data_uri = "data:application/octet-stream;base64," + base64.b64encode(triangle_bin()).decode()
write(f"{SEEDS}/gltf/triangle.gltf", document(data_uri))
write(f"{SEEDS}/gltf/triangle.glb", glb(document(), triangle_bin()))
sparse = [
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
     "sparse": {"count": 1, "indices": {"bufferView": 2, "componentType": 5123},
                "values": {"bufferView": 1}}},
    {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
    {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
]
write(f"{SEEDS}/gltf/sparse.glb", glb(document(accessors=sparse), triangle_bin()))

# Bad glTF/GLB for the corpus.
good_glb = glb(document(), triangle_bin())
write(f"{CORPUS}/glb_truncated.glb", good_glb[: len(good_glb) - 30])
write(f"{CORPUS}/glb_short_header.glb", good_glb[:10])
write(f"{CORPUS}/glb_garbage.glb", bytes(random.Random(7).randrange(256) for _ in range(64)))
bad_view = [
    {"bufferView": 0, "componentType": 5126, "count": 300, "type": "VEC3",
     "min": [0, 0, 0], "max": [1, 1, 0]},
    {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
    {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
]
write(f"{CORPUS}/glb_accessor_overflow.glb", glb(document(accessors=bad_view), triangle_bin()))
write(f"{CORPUS}/gltf_truncated.gltf", document(data_uri)[:200])
bad_index = document(data_uri, extra={"meshes": [{"primitives": [
    {"attributes": {"POSITION": 7}, "indices": 2}]}]})
write(f"{CORPUS}/gltf_bad_accessor_index.gltf", bad_index)
# A mesh shown 2^20 times through shared subtrees: 20 levels of two children each.
nodes = [{"children": [i + 1, i + 1]} for i in range(20)] + [{"mesh": 0}]
big = [
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
     "min": [0, 0, 0], "max": [1, 1, 0]},
    {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
    {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
]
write(f"{CORPUS}/gltf_node_explosion.gltf",
      document(data_uri, accessors=big, extra={"nodes": nodes}))
# 100 triangles shown 2^16 times (16 levels of shared subtrees): within the node limit, but
# 19.7 million vertices to decode from a 3.6 kB buffer.
zeros = "data:application/octet-stream;base64," + base64.b64encode(bytes(3600)).decode()
instanced = {
    "asset": {"version": "2.0"},
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"children": [i + 1, i + 1]} for i in range(16)] + [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 300, "type": "VEC3",
                   "min": [0, 0, 0], "max": [0, 0, 0]}],
    "bufferViews": [{"buffer": 0, "byteLength": 3600}],
    "buffers": [{"byteLength": 3600, "uri": zeros}],
}
write(f"{CORPUS}/gltf_instanced_too_often.gltf", json.dumps(instanced))
write(f"{CORPUS}/gltf_dev_zero_buffer.gltf", document("/dev/zero"))
write(f"{CORPUS}/gltf_missing_buffer.gltf", document("nowhere.bin"))

# --- PLY ---------------------------------------------------------------------------------

def binary_ply(order="little", vertex_count=4, faces=((0, 1, 2), (0, 2, 3))):
    e = "<" if order == "little" else ">"
    head = (f"ply\nformat binary_{order}_endian 1.0\nelement vertex {vertex_count}\n"
            "property float x\nproperty float y\nproperty float z\n"
            "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
            f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    out = head.encode()
    for p in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0.5)]:
        out += struct.pack(e + "3f", *p)
    out += struct.pack(e + "2i", 0, 1)
    for f in faces:
        out += struct.pack(e + "B", len(f)) + struct.pack(e + f"{len(f)}i", *f)
    return out


write(f"{SEEDS}/ply/quad_le.ply", binary_ply("little"))
write(f"{SEEDS}/ply/quad_be.ply", binary_ply("big", faces=((0, 1, 2, 3),)))
good_ply = binary_ply()
write(f"{CORPUS}/ply_binary_truncated.ply", good_ply[:-7])
write(f"{CORPUS}/ply_binary_huge_count.ply", binary_ply(vertex_count=2**31))
write(f"{CORPUS}/ply_binary_bad_index.ply", binary_ply(faces=((0, 1, 2), (0, 9, 3))))

# --- binary garbage for the text formats ---------------------------------------------------

rng = random.Random(11)
garbage = bytes(rng.randrange(256) for _ in range(256))
write(f"{CORPUS}/garbage.toml", garbage)
write(f"{CORPUS}/garbage.ply", garbage)

# --- pipeline seeds: bytes the pipeline target reads as options and coordinates ------------

rng = random.Random(5)
for i in range(4):
    write(f"{SEEDS}/pipeline/random{i}.bin", bytes(rng.randrange(256) for _ in range(300)))
