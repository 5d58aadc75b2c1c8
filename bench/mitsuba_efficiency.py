#!/usr/bin/env python3
"""Efficiency of Caustic's path tracer against Mitsuba 3's LLVM path tracer.

    python3 bench/mitsuba_efficiency.py            # cornell-diffuse, 256x256, 16/64/256 spp

Efficiency = 1 / (MSE x seconds), MSE against a converged reference, seconds = wall time of
the render alone (no scene loading, no image writing), same machine, same scene, same
resolution, both renderers on all cores. Mitsuba is only a measuring stick: it lives in a
virtual environment under build-mitsuba-venv/ (ignored by git) that this script creates
and fills from PyPI (mitsuba==3.9.1 and its drjit, numpy) when missing, then re-runs itself
inside it. Caustic never links or imports it.

What it does:
  1. converts the Caustic glTF scene into a Mitsuba scene dict (see GltfScene / to_mitsuba:
     only Lambertian, ideal-mirror and smooth-dielectric materials and emissive triangles are
     supported (so the default cornell-box scene converts too), anything else is an
     error);
  2. takes the reference: the EXR shipped beside the scene (shared/refs/<name>/<name>.exr,
     its own noise read from shared/refs/README.md), else a long render by Caustic's own
     path tracer (two halves with different seeds; noise = RMSE(half1 - half2) / 2);
  3. renders with Mitsuba (llvm_ad_rgb, path, max_depth -1, box filter; its independent
     sampler, and by default its multijitter and ldsampler ones too; mi.render calls of at
     most 64 spp, averaged, which is faster than one huge call) and Caustic (path,
     independent and sobol samplers, and sobol with --traversal fast; any sampler with extra
     render flags by --samplers) at each spp, several seeds each;
  4. MSE_true = MSE_measured - noise^2 (the reference's own error adds its variance to every
     measured MSE); efficiency = 1 / (MSE_true x seconds), seconds the fastest of the
     repeats, the renderers interleaved repeat by repeat, each timed render started only
     once the cores are >= 90 % idle (waiting 30 s at most; the machine may be shared);
  5. checks the conversion (Mitsuba's mean RGB against the reference's, and that its MSE
     falls as 1/spp, which a mirrored camera or a wrong light side would break), prints a
     table, the efficiency ratio of each row over Mitsuba-independent per spp and that of the
     best Caustic row over the best Mitsuba row, writes
     bench/results/mitsuba_efficiency.json.

Mitsuba timing: every spp gets one untimed warm-up render first (it JIT-compiles the
kernel, or loads it from Dr.Jit's kernel cache); its time is reported separately as
"first_render_seconds" and never enters the efficiency.
"""

import argparse
import glob
import json
import math
import os
import platform
import re
import resource
import shutil
import statistics
import struct
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SHARED = os.path.normpath(os.path.join(REPO, "..", "shared"))
VENV = os.path.join(REPO, "build-mitsuba-venv")
WORK = os.path.join(REPO, "build-mibench")  # scratch: renders, cached references, a copy of caustic
MITSUBA_VERSION = "3.9.1"
MIN_LLVM = 17      # see find_libllvm
APT_LLVM = "libllvm19"  # Debian 12 (bookworm) main
DEFAULT_SCENE = os.path.join(SHARED, "refs", "cornell-diffuse", "cornell-diffuse.gltf")
DEFAULT_OUT = os.path.join(HERE, "results", "mitsuba_efficiency.json")


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def die(msg):
    print("mitsuba_efficiency: error: " + msg, file=sys.stderr)
    sys.exit(2)


# ---------------------------------------------------------------------------------------
# 1. The environment: venv with mitsuba, and an LLVM shared library Dr.Jit accepts.
# ---------------------------------------------------------------------------------------

def venv_python():
    return os.path.join(VENV, "bin", "python")


def venv_ready():
    py = venv_python()
    if not os.path.exists(py):
        return False
    check = ("import mitsuba, drjit, numpy, sys; "
             f"sys.exit(0 if mitsuba.__version__ == '{MITSUBA_VERSION}' else 1)")
    return subprocess.run([py, "-c", check], capture_output=True).returncode == 0


def find_libllvm():
    """An LLVM that Dr.Jit 1.5 can use. LLVM 14 is refused at start-up (Dr.Jit needs opaque
    pointers, LLVM >= 15); Debian 12's LLVM 15 starts but aborts compiling Mitsuba's first
    kernel ("LLVM ERROR: Cannot select: f32 = fminimum"). Debian 12's libllvm19 works."""
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env and os.path.exists(env):
        return env
    found = []
    for d in ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib", "/usr/local/lib"):
        for p in glob.glob(os.path.join(d, "libLLVM-*.so*")) + glob.glob(os.path.join(d, "llvm-*", "lib", "libLLVM*.so*")):
            m = re.search(r"libLLVM-?(\d+)", p)
            if m and int(m.group(1)) >= MIN_LLVM:
                found.append((int(m.group(1)), p))
    if not found:
        return None
    return sorted(found)[-1][1]


def ensure_environment():
    """Create/fill the venv if needed and re-exec this script inside it."""
    if os.path.realpath(sys.prefix) == os.path.realpath(VENV):
        return
    if not venv_ready():
        log(f"mitsuba_efficiency: creating {VENV} with mitsuba=={MITSUBA_VERSION}")
        if not os.path.exists(venv_python()):
            subprocess.run([sys.executable, "-m", "venv", VENV], check=True)
        subprocess.run([venv_python(), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                        f"mitsuba=={MITSUBA_VERSION}", "numpy"], check=True)
        if not venv_ready():
            die(f"mitsuba {MITSUBA_VERSION} did not install into {VENV}")
    llvm = find_libllvm()
    if llvm is None and os.geteuid() == 0 and shutil.which("apt-get"):
        log(f"mitsuba_efficiency: no libLLVM >= {MIN_LLVM} found; apt-get install {APT_LLVM}")
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        subprocess.run(["apt-get", "update", "-qq"], check=True, env=env)
        subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", APT_LLVM],
                       check=True, env=env)
        llvm = find_libllvm()
    if llvm is None:
        die(f"no libLLVM >= {MIN_LLVM} shared library found (Dr.Jit refuses LLVM 14 and fails on "
            f"LLVM 15); install Debian's {APT_LLVM} or set DRJIT_LIBLLVM_PATH")
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=llvm)
    # (sys.argv[0]: the script that was run, which may be another one importing this module.)
    os.execve(venv_python(), [venv_python(), os.path.abspath(sys.argv[0])] + sys.argv[1:], env)


# ---------------------------------------------------------------------------------------
# 2. glTF -> world-space triangles, materials, camera (the rules of scene-conventions.md)
# ---------------------------------------------------------------------------------------

SUPPORTED = """Supported by the converter (anything else is an error, not a silent approximation):
  - triangle primitives (mode 4; other modes are skipped with a warning, as Caustic does),
    indexed or not, float POSITION, optional float NORMAL; node TRS or matrix transforms
    (a mirroring transform flips the winding, as Caustic does);
  - materials that Caustic renders as Lambertian: metallicFactor 0, roughnessFactor 1, no
    transmission, no baseColorTexture -> Mitsuba 'twosided' 'diffuse' with baseColorFactor
    (Caustic reflects from both sides); no material -> albedo 0.8;
  - ideal mirrors (metallicFactor 1, roughnessFactor 0, no transmission) -> 'twosided'
    'conductor' with material 'none' (reflectance 1 at every angle) and
    specular_reflectance = baseColorFactor;
  - smooth dielectrics (transmissionFactor > 0, roughnessFactor 0) -> 'dielectric' with
    int_ior = KHR_materials_ior.ior (default 1.5), ext_ior 1 and specular_transmittance =
    baseColorFactor (Caustic tints each transmission by it); no textures on either;
  - emission: emissiveFactor x KHR_materials_emissive_strength on such a material ->
    'area' emitter on that primitive, front (counter-clockwise) face only; emissive meshes
    are given to Mitsuba without vertex normals so it emits on the geometric normal's side,
    which is the counter-clockwise front face of glTF;
  - the first perspective camera depth first -> 'perspective', fov_axis 'y', box filter;
  - scene extras.background [r, g, b] -> 'constant' emitter;
  - KHR_lights_punctual point lights -> 'point' emitters, intensity = color x intensity
    (W/sr in Caustic's conventions, as in Mitsuba's).
Not supported: GGX/metal materials, textures, spot and directional lights."""


def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def node_matrix(node):
    if "matrix" in node:
        m = node["matrix"]  # column-major
        return [[m[c * 4 + r] for c in range(4)] for r in range(4)]
    t = node.get("translation", [0, 0, 0])
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    s = node.get("scale", [1, 1, 1])
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + [[0, 0, 0, 1]]


class GltfScene:
    """World-space primitives, materials and camera of a .gltf/.glb (see SUPPORTED)."""

    COMPONENTS = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
    WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def __init__(self, path):
        import numpy as np
        self.np = np
        self.path = path
        with open(path, "rb") as f:
            data = f.read()
        self.glb_bin = None
        if data[:4] == b"glTF":
            length = struct.unpack_from("<I", data, 8)[0]
            off, js = 12, None
            while off < length:
                clen, ctype = struct.unpack_from("<II", data, off)
                chunk = data[off + 8: off + 8 + clen]
                if ctype == 0x4E4F534A:
                    js = json.loads(chunk)
                elif ctype == 0x004E4942:
                    self.glb_bin = chunk
                off += 8 + clen
            self.gltf = js
        else:
            self.gltf = json.loads(data)
        g = self.gltf
        self.buffers = []
        for b in g.get("buffers", []):
            if "uri" not in b:
                self.buffers.append(self.glb_bin)
            elif b["uri"].startswith("data:"):
                import base64
                self.buffers.append(base64.b64decode(b["uri"].split(",", 1)[1]))
            else:
                with open(os.path.join(os.path.dirname(path), b["uri"]), "rb") as f:
                    self.buffers.append(f.read())
        self.punctual = g.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
        for li in self.punctual:
            if li.get("type") != "point":
                die(f"{path}: KHR_lights_punctual light '{li.get('name')}' is a {li.get('type')} light; "
                    "the converter supports point lights only\n" + SUPPORTED)
        self.point_lights = []  # (world position, W/sr RGB)
        self.materials = [self.material(i, m) for i, m in enumerate(g.get("materials", []))]
        self.primitives = []  # dicts: positions (n,3), normals (n,3)|None, faces (m,3), material index|None
        self.camera = None
        scene_index = g.get("scene", 0)
        scene = g["scenes"][scene_index]
        self.background = None
        bg = scene.get("extras", {}).get("background")
        if bg is not None:
            self.background = [float(v) for v in bg]
        ident = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
        for n in scene.get("nodes", []):
            self.visit(n, ident)
        if self.camera is None:
            die(f"{path}: no perspective camera")

    def material(self, i, m):
        name = m.get("name", f"material {i}")
        pbr = m.get("pbrMetallicRoughness", {})
        ext = m.get("extensions", {})
        metallic = pbr.get("metallicFactor", 1.0)
        roughness = pbr.get("roughnessFactor", 1.0)
        transmission = ext.get("KHR_materials_transmission", {}).get("transmissionFactor", 0.0)
        # The classification of scene-conventions.md, in its order.
        if transmission > 0 and roughness == 0:
            kind = "dielectric"
        elif metallic == 1 and roughness == 0:
            kind = "mirror"
        elif metallic == 0 and roughness == 1 and transmission == 0:
            kind = "diffuse"
        else:
            die(f"{self.path}: material '{name}' (metallic {metallic}, roughness {roughness}, "
                f"transmission {transmission}) is glossy (GGX), which the converter does not support\n" + SUPPORTED)
        if "baseColorTexture" in pbr or "emissiveTexture" in m:
            die(f"{self.path}: material '{name}' has a texture\n" + SUPPORTED)
        strength = ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        emission = [float(v) * strength for v in m.get("emissiveFactor", [0, 0, 0])]
        if kind != "diffuse" and any(v > 0 for v in emission):
            die(f"{self.path}: material '{name}' is an emissive {kind}, which the converter does not support\n" + SUPPORTED)
        return {"name": name, "kind": kind, "albedo": [float(v) for v in pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]],
                "ior": float(ext.get("KHR_materials_ior", {}).get("ior", 1.5)), "emission": emission}

    def accessor(self, index):
        np = self.np
        a = self.gltf["accessors"][index]
        fmt, size = self.COMPONENTS[a["componentType"]]
        width = self.WIDTH[a["type"]]
        count = a["count"]
        if "bufferView" not in a:
            return np.zeros((count, width))
        bv = self.gltf["bufferViews"][a["bufferView"]]
        buf = self.buffers[bv["buffer"]]
        start = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = bv.get("byteStride", size * width)
        dtype = np.dtype("<" + fmt)
        out = np.ndarray((count, width), dtype=dtype, buffer=buf, offset=start, strides=(stride, size)).copy()
        if "sparse" in a:
            die(f"{self.path}: sparse accessor {index} not supported")
        return out

    def visit(self, index, parent):
        np = self.np
        node = self.gltf["nodes"][index]
        world = mat_mul(parent, node_matrix(node))
        if "mesh" in node:
            W = np.array(world, dtype=np.float64)
            lin = W[:3, :3]
            det = np.linalg.det(lin)
            mesh = self.gltf["meshes"][node["mesh"]]
            for pi, prim in enumerate(mesh["primitives"]):
                where = f"mesh '{mesh.get('name', node['mesh'])}' primitive {pi} in node '{node.get('name', index)}'"
                if prim.get("mode", 4) != 4:
                    log(f"mitsuba_efficiency: warning: {where}: mode {prim.get('mode')} is not triangles; skipped")
                    continue
                pos = self.accessor(prim["attributes"]["POSITION"]).astype(np.float64)
                pos = pos @ lin.T + W[:3, 3]
                nrm = None
                if "NORMAL" in prim["attributes"]:
                    n = self.accessor(prim["attributes"]["NORMAL"]).astype(np.float64)
                    n = n @ np.linalg.inv(lin)  # (inverse transpose) applied to row vectors
                    n /= np.linalg.norm(n, axis=1, keepdims=True)
                    nrm = n
                if "indices" in prim:
                    faces = self.accessor(prim["indices"]).astype(np.int64).reshape(-1, 3)
                else:
                    faces = np.arange(len(pos)).reshape(-1, 3)
                if det < 0:
                    faces = faces[:, [0, 2, 1]]
                e = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
                keep = np.linalg.norm(e, axis=1) > 0
                faces = faces[keep]
                self.primitives.append({"name": where, "positions": pos, "normals": nrm,
                                        "faces": faces, "material": prim.get("material")})
        light = node.get("extensions", {}).get("KHR_lights_punctual", {}).get("light")
        if light is not None:
            li = self.punctual[light]
            colour = [float(v) for v in li.get("color", [1, 1, 1])]
            self.point_lights.append(([float(world[i][3]) for i in range(3)],
                                      [c * float(li.get("intensity", 1)) for c in colour]))
        if "camera" in node and self.camera is None:
            cam = self.gltf["cameras"][node["camera"]]
            if cam.get("type") == "perspective":
                W = np.array(world, dtype=np.float64)
                fwd = -W[:3, 2]
                fwd /= np.linalg.norm(fwd)
                x = W[:3, 0]
                right = x - x.dot(fwd) * fwd
                right /= np.linalg.norm(right)
                y = W[:3, 1]
                up = y - y.dot(fwd) * fwd - y.dot(right) * right
                up /= np.linalg.norm(up)
                self.camera = {"name": node.get("name", f"camera {node['camera']}"), "origin": W[:3, 3],
                               "right": right, "up": up, "forward": fwd,
                               "yfov": cam["perspective"]["yfov"],
                               "znear": cam["perspective"].get("znear", 0.01)}
            else:
                log(f"mitsuba_efficiency: warning: camera of node '{node.get('name', index)}' is not perspective; skipped")
        for c in node.get("children", []):
            self.visit(c, world)


def to_mitsuba(scene, width, height, spp, seed=0, sampler="independent"):
    """The Mitsuba scene dict of a GltfScene (call after mi.set_variant)."""
    import mitsuba as mi
    import drjit as dr
    np = scene.np
    default = {"name": "default", "kind": "diffuse", "albedo": [0.8, 0.8, 0.8], "emission": [0, 0, 0]}
    c = scene.camera
    # Mitsuba's camera looks down local +Z with +Y up and +X to the image's LEFT
    # (look_at builds columns left, up, dir); glTF/Caustic's looks down -Z with +X right.
    to_world = np.eye(4)
    to_world[:3, 0] = -c["right"]
    to_world[:3, 1] = c["up"]
    to_world[:3, 2] = c["forward"]
    to_world[:3, 3] = c["origin"]
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": -1},
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": math.degrees(c["yfov"]),
            "near_clip": float(c["znear"]),
            "to_world": mi.ScalarTransform4f(to_world.tolist()),
            "sampler": {"type": sampler, "sample_count": spp, "seed": seed},
            "film": {"type": "hdrfilm", "width": width, "height": height, "pixel_format": "rgb",
                     "rfilter": {"type": "box"}},
        },
    }
    if scene.background is not None and any(v > 0 for v in scene.background):
        d["background"] = {"type": "constant", "radiance": {"type": "rgb", "value": scene.background}}
    emitters = 0
    for i, p in enumerate(scene.primitives):
        m = default if p["material"] is None else scene.materials[p["material"]]
        emissive = any(v > 0 for v in m["emission"])
        props = mi.Properties()
        colour = {"type": "rgb", "value": m["albedo"]}
        if m["kind"] == "dielectric":
            bsdf = {"type": "dielectric", "int_ior": m["ior"], "ext_ior": 1.0, "specular_transmittance": colour}
        elif m["kind"] == "mirror":
            bsdf = {"type": "twosided", "bsdf": {"type": "conductor", "material": "none", "specular_reflectance": colour}}
        else:
            bsdf = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": colour}}
        props["bsdf"] = mi.load_dict(bsdf)
        if emissive:
            props["emitter"] = mi.load_dict({"type": "area", "radiance": {"type": "rgb", "value": m["emission"]}})
            emitters += 1
        # No vertex normals on emitters: Mitsuba then emits on the geometric normal's side,
        # the counter-clockwise (front) side that glTF and Caustic emit from.
        normals = p["normals"] if (p["normals"] is not None and not emissive) else None
        mesh = mi.Mesh(f"prim{i}", len(p["positions"]), len(p["faces"]), props=props,
                       has_vertex_normals=normals is not None)
        params = mi.traverse(mesh)
        params["vertex_positions"] = dr.ravel(mi.Point3f(p["positions"].astype(np.float32).T))
        params["faces"] = dr.ravel(mi.Vector3u(p["faces"].astype(np.uint32).T))
        if normals is not None:
            params["vertex_normals"] = dr.ravel(mi.Normal3f(normals.astype(np.float32).T))
        params.update()
        d[f"prim{i}"] = mesh
    for i, (position, intensity) in enumerate(scene.point_lights):
        d[f"point{i}"] = {"type": "point", "position": position,
                          "intensity": {"type": "rgb", "value": intensity}}
        emitters += 1
    if emitters == 0 and "background" not in d:
        die(f"{scene.path}: no emissive material and no background: nothing emits light")
    return d


# ---------------------------------------------------------------------------------------
# 3. Images and errors
# ---------------------------------------------------------------------------------------

def read_exr(path):
    import mitsuba as mi
    import numpy as np
    b = mi.Bitmap(path)
    a = np.array(b, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    return a[:, :, :3]


def write_exr(path, img):
    import mitsuba as mi
    import numpy as np
    mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB).write(path)


def mse(img, ref):
    import numpy as np
    return float(np.mean((img - ref) ** 2))


# ---------------------------------------------------------------------------------------
# 4. Renderers
# ---------------------------------------------------------------------------------------

class Caustic:
    def __init__(self, binary, threads, width, height):
        os.makedirs(WORK, exist_ok=True)
        # A private copy: the build directory may be rebuilt while we measure. A binary caught
        # mid-link (empty, not executable, or too fresh) is waited for and copied again.
        self.binary = os.path.join(WORK, "caustic-bench")
        for attempt in range(20):
            fresh = time.time() - os.path.getmtime(binary) < 5 if os.path.exists(binary) else True
            if not fresh:
                shutil.copy2(binary, self.binary)
                if subprocess.run([self.binary, "--help"], capture_output=True).returncode == 0:
                    break
            log(f"mitsuba_efficiency: {binary} is being rebuilt; waiting")
            time.sleep(10)
        else:
            die(f"{binary} does not run")
        self.source = binary
        self.threads, self.width, self.height = threads, width, height

    @staticmethod
    def variant_flags(variant):
        """A --samplers entry: a sampler name, optionally followed by +flag=value items that
        become extra render flags, e.g. sobol+traversal=fast+rr-depth=5."""
        sampler, *extra = variant.split("+")
        flags = ["--sampler", sampler]
        for item in extra:
            key, eq, value = item.partition("=")
            if not key or not eq:
                die(f"--samplers: '{item}' in '{variant}' is not flag=value")
            flags += ["--" + key, value]
        return flags

    def render(self, scene, spp, variant, seed, tag):
        out = os.path.join(WORK, f"{tag}.exr")
        stats = os.path.join(WORK, f"{tag}.json")
        cmd = [self.binary, "render", scene, "-o", out, "--width", str(self.width), "--height", str(self.height),
               "--spp", str(spp), "--method", "path", *self.variant_flags(variant), "--seed", str(seed),
               "--threads", str(self.threads), "--stats", stats, "-q"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        r = subprocess.run(cmd, capture_output=True, text=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)  # whole process
        if r.returncode != 0:
            die("caustic failed: " + " ".join(cmd) + "\n" + r.stderr)
        with open(stats) as f:
            s = json.load(f)
        if int(s["samples_per_pixel"]["value"]) != spp:
            die(f"caustic rendered {s['samples_per_pixel']} spp, asked {spp}")
        img = read_exr(out)
        return img, float(s["pass_seconds"]["render"]), cpu


def build_caustic(build_dir):
    log(f"mitsuba_efficiency: building caustic in {build_dir}")
    subprocess.run(["cmake", "-S", REPO, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release"], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", build_dir, "-j2", "--target", "caustic"], check=True,
                   stdout=subprocess.DEVNULL)
    return os.path.join(build_dir, "caustic")


def git_state():
    """The commit, and the paths that differ from it (the binary may hold uncommitted work)."""
    try:
        head = subprocess.run(["git", "-C", REPO, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
        status = subprocess.run(["git", "--no-optional-locks", "-C", REPO, "status", "--porcelain"], capture_output=True, text=True).stdout
        return {"commit": head, "uncommitted_paths": [l.strip() for l in status.splitlines()]}
    except OSError:
        return {}


def shipped_reference(scene_path):
    """(exr, noise_rmse, spp) of a reference shipped beside the scene, else None."""
    stem = os.path.splitext(os.path.basename(scene_path))[0]
    exr = os.path.join(os.path.dirname(scene_path), stem + ".exr")
    if not os.path.exists(exr):
        return None
    readme = os.path.join(os.path.dirname(os.path.dirname(scene_path)), "README.md")
    if os.path.exists(readme):
        with open(readme) as f:
            for line in f:
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                if len(cells) >= 4 and cells[0] == stem:
                    try:
                        return exr, float(cells[3]), int(cells[2]), readme
                    except ValueError:
                        pass
    return exr, None, None, None


def cpu_idle_fraction(interval=0.5):
    """Fraction of all cores idle over `interval` seconds (from /proc/stat; 1.0 if unknown)."""
    def read():
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return v[3] + v[4], sum(v[:8])
    try:
        i0, t0 = read()
        time.sleep(interval)
        i1, t1 = read()
        return (i1 - i0) / max(1, t1 - t0)
    except OSError:
        return 1.0


def wait_for_idle(threshold, max_wait):
    """Before a timed render on a shared machine: wait (at most max_wait s) until others leave
    the cores at least `threshold` idle. Returns (idle fraction seen last, seconds waited)."""
    start = time.perf_counter()
    idle = cpu_idle_fraction()
    while idle < threshold and time.perf_counter() - start < max_wait:
        time.sleep(1.0)
        idle = cpu_idle_fraction()
    return idle, time.perf_counter() - start


def summarize(rows, noise2, threshold):
    """Seconds: the fastest repeat (the machine is shared; the minimum is the least disturbed
    figure, and the renderers ran interleaved). MSE: the mean over the repeats' seeds."""
    secs = [r["seconds"] for r in rows]
    cpus = [r["cpu_seconds"] for r in rows]
    mses = [r["mse"] for r in rows]
    m = statistics.mean(mses)
    m_true = m - noise2
    t = min(secs)
    return {
        "runs": len(rows),
        "runs_started_quiet": sum(1 for r in rows if r["idle_before"] is None or r["idle_before"] >= threshold),
        "seconds": t,
        "seconds_median": statistics.median(secs),
        "cpu_seconds_min": min(cpus),
        "mse_measured_mean": m,
        "mse_true": m_true,
        "mse_true_rel_stderr": (statistics.stdev(mses) / math.sqrt(len(mses)) / m_true) if len(mses) > 1 and m_true > 0 else None,
        "efficiency": (1.0 / (m_true * t)) if m_true > 0 else None,
        "mean_rgb": [statistics.mean(r["mean_rgb"][k] for r in rows) for k in range(3)],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=SUPPORTED)
    ap.add_argument("scene", nargs="?", default=DEFAULT_SCENE)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--spp", default="16,64,256", help="comma-separated list (default 16,64,256)")
    ap.add_argument("--repeats", type=int, default=3, help="timed renders (distinct seeds) per renderer and spp")
    ap.add_argument("--threads", type=int, default=0, help="threads for both renderers; 0 = all cores")
    ap.add_argument("--caustic", default=None,
                    help="caustic binary (default: built from this tree in build-mibench/build, so that it matches "
                         "the commit recorded)")
    ap.add_argument("--reference", default=None, help="reference EXR (default: the one shipped beside the scene)")
    ap.add_argument("--reference-noise", type=float, default=None, help="RMSE of the reference itself")
    ap.add_argument("--reference-spp", type=int, default=4096, help="spp of a Caustic reference when none ships")
    ap.add_argument("--mean-tolerance", type=float, default=0.01, help="relative tolerance of Mitsuba's mean RGB vs the reference")
    ap.add_argument("--samplers", default="independent,sobol,sobol+traversal=fast",
                    help="Caustic rows: comma-separated sampler names, each optionally with +flag=value render "
                         "flags (default independent,sobol,sobol+traversal=fast)")
    ap.add_argument("--mitsuba-samplers", default="independent,multijitter,ldsampler",
                    help="Mitsuba samplers to measure (the independent one always is)")
    ap.add_argument("--mitsuba-spp-per-pass", type=int, default=64,
                    help="Mitsuba renders in mi.render calls of at most this many spp (0: one call)")
    ap.add_argument("--idle-threshold", type=float, default=0.9,
                    help="before each timed render wait until this fraction of the cores is idle (0: never wait)")
    ap.add_argument("--idle-max-wait", type=float, default=30.0, help="seconds to wait for idle cores before one render")
    ap.add_argument("--idle-max-wait-total", type=float, default=240.0, help="seconds to wait for idle cores in all")
    ap.add_argument("-o", "--output", default=DEFAULT_OUT)
    args = ap.parse_args()

    ensure_environment()
    import numpy as np
    import mitsuba as mi
    import drjit as dr

    scene_path = os.path.abspath(args.scene)
    spps = [int(s) for s in args.spp.split(",")]
    W, H = args.width, args.height
    os.makedirs(WORK, exist_ok=True)
    ncores = os.cpu_count()
    threads = args.threads or ncores

    mi.set_variant("llvm_ad_rgb")
    mi.set_log_level(mi.LogLevel.Warn)
    dr.set_thread_count(threads)
    log(f"mitsuba_efficiency: mitsuba {mi.__version__}, drjit {dr.__version__}, variant {mi.variant()}, "
        f"{dr.thread_count()} threads, LLVM {os.environ.get('DRJIT_LIBLLVM_PATH')}")

    binary = args.caustic
    if binary is None:
        binary = build_caustic(os.path.join(REPO, "build-mibench", "build"))
    caustic = Caustic(binary, args.threads, W, H)

    # --- the scene, converted
    gs = GltfScene(scene_path)
    t0 = time.perf_counter()
    scene_dict = to_mitsuba(gs, W, H, spps[0])
    mscene = mi.load_dict(scene_dict)
    # Mitsuba's other samplers (its low-discrepancy ones), rendered as further rows named
    # mitsuba-<sampler>: the "mitsuba" row is always the independent sampler.
    mitsuba_samplers = [m for m in args.mitsuba_samplers.split(",") if m and m != "independent"]
    mscenes = {"mitsuba": mscene,
               **{f"mitsuba-{m}": mi.load_dict(to_mitsuba(gs, W, H, spps[0], sampler=m)) for m in mitsuba_samplers}}
    mitsuba_load = time.perf_counter() - t0
    n_tris = sum(len(p["faces"]) for p in gs.primitives)
    log(f"mitsuba_efficiency: {scene_path}: {len(gs.primitives)} primitives, {n_tris} triangles, "
        f"camera '{gs.camera['name']}'")

    # --- the reference
    ref_info = {}
    shipped = shipped_reference(scene_path)
    if args.reference:
        ref_path, noise = args.reference, args.reference_noise
        ref_info = {"source": "given", "path": ref_path}
    elif shipped:
        ref_path, noise, ref_spp, readme = shipped
        if args.reference_noise is not None:
            noise = args.reference_noise
        ref_info = {"source": "shipped (Mitsuba 3.9.1 llvm_ad_rgb, path, unlimited depth)",
                    "path": os.path.relpath(ref_path, REPO), "spp": ref_spp,
                    "noise_from": os.path.relpath(readme, REPO) if readme else "--reference-noise"}
    else:
        half = args.reference_spp // 2
        stem = os.path.splitext(os.path.basename(scene_path))[0]
        ref_path = os.path.join(WORK, f"ref-{stem}-{W}x{H}-{args.reference_spp}.exr")
        meta = ref_path + ".json"
        if os.path.exists(ref_path) and os.path.exists(meta):
            with open(meta) as f:
                noise = json.load(f)["noise_rmse"]
        else:
            log(f"mitsuba_efficiency: no shipped reference; rendering Caustic path x {args.reference_spp} spp")
            a, _, _ = caustic.render(scene_path, half, "independent", 1000001, "ref-a")
            b, _, _ = caustic.render(scene_path, half, "independent", 1000002, "ref-b")
            noise = math.sqrt(mse(a, b)) / 2
            write_exr(ref_path, (a + b) / 2)
            with open(meta, "w") as f:
                json.dump({"noise_rmse": noise}, f)
        ref_info = {"source": f"Caustic path, independent, {args.reference_spp} spp (two halves)",
                    "path": os.path.relpath(ref_path, REPO), "spp": args.reference_spp}
    if noise is None:
        die("the reference's own noise (RMSE) is unknown: pass --reference-noise")
    ref = read_exr(ref_path)
    if ref.shape[:2] != (H, W):
        die(f"reference {ref_path} is {ref.shape[1]}x{ref.shape[0]}, the benchmark renders {W}x{H}")
    noise2 = noise * noise
    ref_mean = ref.reshape(-1, 3).mean(0)
    ref_info.update({"noise_rmse": noise, "noise_mse_subtracted": noise2, "mean_rgb": ref_mean.tolist()})
    log(f"mitsuba_efficiency: reference {ref_path}: mean RGB {np.round(ref_mean, 4).tolist()}, own noise "
        f"RMSE {noise} (MSE_true = MSE_measured - {noise2:.3g})")

    # --- measure. One heavy process at a time (renders are sequential), and the renderers
    # interleaved repeat by repeat, so that load from other users of the machine falls on
    # both alike; the efficiency uses the fastest of the repeats (see summarize).
    samplers = args.samplers.split(",")
    runs = {"mitsuba": {}, **{f"caustic-{s}": {} for s in samplers}, **{m: {} for m in mscenes if m != "mitsuba"}}
    first_render = {}
    load_before = os.getloadavg()

    per_pass = args.mitsuba_spp_per_pass or max(spps)

    def mitsuba_render(spp, seed, name="mitsuba"):
        """mi.render in passes of at most per_pass spp (distinct seeds), averaged. One call
        with all 256 spp at 256x256 (16.7M lanes at once) is ~1.5x slower than 4 x 64 here."""
        acc, done, i = 0.0, 0, 0
        while done < spp:
            n = min(per_pass, spp - done)
            out = mi.render(mscenes[name], spp=n, seed=seed * 1000 + i)
            acc = acc + np.array(out, dtype=np.float64) * n  # np.array forces the evaluation
            done, i = done + n, i + 1
        return acc / spp

    waited = [0.0]

    def quiet():
        if args.idle_threshold <= 0:
            return None
        budget = max(0.0, min(args.idle_max_wait, args.idle_max_wait_total - waited[0]))
        idle, w = wait_for_idle(args.idle_threshold, budget)
        waited[0] += w
        return round(idle, 3)

    def row(seed, img, secs, cpu, idle):
        return {"seed": seed, "seconds": secs, "cpu_seconds": cpu, "idle_before": idle, "mse": mse(img, ref),
                "mean_rgb": img.reshape(-1, 3).mean(0).tolist()}

    for spp in spps:
        t0 = time.perf_counter()
        img = mitsuba_render(spp, 999)
        first_render[spp] = time.perf_counter() - t0
        for name in mscenes:
            if name != "mitsuba":
                mitsuba_render(spp, 999, name)  # its warm-up too
        for name in runs:
            runs[name][spp] = []
        for k in range(args.repeats):
            seed = k + 1
            idle = quiet()
            t0, c0 = time.perf_counter(), time.process_time()
            img = mitsuba_render(spp, seed)
            runs["mitsuba"][spp].append(row(seed, img, time.perf_counter() - t0, time.process_time() - c0, idle))
            for sampler in samplers:
                idle = quiet()
                img, secs, cpu = caustic.render(scene_path, spp, sampler, seed, f"caustic-{sampler}-{spp}")
                runs[f"caustic-{sampler}"][spp].append(row(seed, img, secs, cpu, idle))
            for name in mscenes:
                if name == "mitsuba":
                    continue
                idle = quiet()
                t0, c0 = time.perf_counter(), time.process_time()
                mimg = mitsuba_render(spp, seed, name)
                runs[name][spp].append(row(seed, mimg, time.perf_counter() - t0, time.process_time() - c0, idle))
        if spp == spps[-1]:
            write_exr(os.path.join(WORK, f"mitsuba-{spp}.exr"), img)
        log(f"  {spp} spp: mitsuba first (warm-up) render {first_render[spp]:.2f} s")
        for name in runs:
            rows = runs[name][spp]
            log(f"  {name:20s} {spp:5d} spp: {[round(r['seconds'], 2) for r in rows]} s, "
                "MSE " + str([float(f"{r['mse']:.3g}") for r in rows]))
    one_call = None
    if per_pass < max(spps):  # for the record: the same top spp in one mi.render call
        t0 = time.perf_counter()
        np.array(mi.render(mscene, spp=max(spps), seed=4242), dtype=np.float64)
        one_call = {"spp": max(spps), "seconds": time.perf_counter() - t0}
    load_after = os.getloadavg()

    summary = {name: {spp: summarize(rows, noise2, args.idle_threshold) for spp, rows in per.items()} for name, per in runs.items()}
    for spp in spps:
        summary["mitsuba"][spp]["first_render_seconds"] = first_render[spp]

    # --- checks of the conversion
    checks = {}
    top = summary["mitsuba"][spps[-1]]
    rel = [float(abs(top["mean_rgb"][k] - ref_mean[k]) / ref_mean[k]) for k in range(3)]
    checks["mitsuba_mean_rgb_vs_reference"] = {"mitsuba": top["mean_rgb"], "reference": ref_mean.tolist(),
                                               "relative_difference": rel, "tolerance": args.mean_tolerance,
                                               "ok": bool(max(rel) < args.mean_tolerance)}
    var = [summary["mitsuba"][s]["mse_true"] * s for s in spps]
    spread = max(var) / min(var) if min(var) > 0 else float("inf")
    checks["mitsuba_mse_scales_as_1_over_spp"] = {"mse_true_x_spp": var, "max_over_min": spread, "ok": bool(spread < 1.5)}
    ok = all(c["ok"] for c in checks.values())

    # --- table
    names = list(runs)
    print(f"\nscene {os.path.relpath(scene_path, REPO)}  {W}x{H}  threads {threads} (both)  "
          f"reference noise RMSE {noise} subtracted (MSE_true = MSE - {noise2:.2g})")
    print(f"seconds = fastest of {args.repeats} interleaved render-only wall times; MSE = mean over "
          f"{args.repeats} seeds (+- its standard error); eff = 1/(MSE_true x seconds); cpu s = CPU seconds of all threads (caustic: whole process), "
          f"only to show contention; quiet = repeats started with the cores >= {args.idle_threshold:.0%} idle")
    print(f"{'renderer':20s} {'spp':>5s} {'seconds':>8s} {'(median)':>8s} {'cpu s':>7s} {'MSE_true':>10s} "
          f"{'+-':>5s} {'MSE x spp':>10s} {'efficiency':>11s} {'quiet':>5s}")
    for spp in spps:
        for name in names:
            s = summary[name][spp]
            eff = f"{s['efficiency']:.4g}" if s["efficiency"] else "n/a"
            se = f"{100 * s['mse_true_rel_stderr']:4.0f}%" if s["mse_true_rel_stderr"] is not None else "  n/a"
            print(f"{name:20s} {spp:5d} {s['seconds']:8.3f} {s['seconds_median']:8.3f} {s['cpu_seconds_min']:7.2f} "
                  f"{s['mse_true']:10.4g} {se} {s['mse_true'] * spp:10.4g} {eff:>11s} {s['runs_started_quiet']:>3d}/{s['runs']}")
    ratios = {}
    print(f"\n{'efficiency ratio over mitsuba (indep.)':34s}" + "".join(f"{spp:>9d}" for spp in spps))
    for name in names[1:]:
        ratios[name] = {}
        line = f"{name:34s}"
        for spp in spps:
            a, b = summary[name][spp]["efficiency"], summary["mitsuba"][spp]["efficiency"]
            r = a / b if a and b else None
            ratios[name][spp] = r
            line += f"{r:9.3f}" if r else f"{'n/a':>9s}"
        print(line)
    # Each renderer at its best: Caustic's most efficient sampler against Mitsuba's.
    best = {}
    if len(mscenes) > 1:
        print(f"\n{'best Caustic / best Mitsuba':34s}" + "".join(f"{spp:>9d}" for spp in spps))
        line = f"{'':34s}"
        for spp in spps:
            c = max((n for n in names if n.startswith("caustic-")), key=lambda n: summary[n][spp]["efficiency"] or 0)
            m = max((n for n in names if n.startswith("mitsuba")), key=lambda n: summary[n][spp]["efficiency"] or 0)
            a, b = summary[c][spp]["efficiency"], summary[m][spp]["efficiency"]
            best[spp] = {"caustic": c, "mitsuba": m, "ratio": a / b if a and b else None}
            line += f"{best[spp]['ratio']:9.3f}" if best[spp]["ratio"] else f"{'n/a':>9s}"
        print(line)
        print("  (" + "; ".join(f"{spp}: {best[spp]['caustic']} vs {best[spp]['mitsuba']}" for spp in spps) + ")")
    print(f"load average before/after: {[round(v, 2) for v in load_before]} / {[round(v, 2) for v in load_after]}; "
          f"waited {waited[0]:.0f} s in all for idle cores (>= {args.idle_threshold:.0%}) before timed renders")
    print("\nMitsuba first render per spp (JIT compile or kernel-cache load, excluded): " +
          ", ".join(f"{spp}: {first_render[spp]:.2f} s" for spp in spps) + f"; scene load {mitsuba_load:.2f} s")
    print(f"Mitsuba renders in mi.render calls of at most {per_pass} spp" +
          (f"; {one_call['spp']} spp in one call took {one_call['seconds']:.2f} s (not used)" if one_call else ""))
    for k, c in checks.items():
        print(f"check {k}: {'ok' if c['ok'] else 'FAILED'}  " +
              (f"rel. diff {[round(v, 4) for v in c['relative_difference']]}" if "relative_difference" in c
               else f"MSE x spp max/min {c['max_over_min']:.3f}"))

    result = {
        "benchmark": "bench/mitsuba_efficiency.py",
        "scene": os.path.relpath(scene_path, REPO),
        "width": W, "height": H, "spp": spps, "repeats": args.repeats,
        "efficiency": "1 / (MSE_true * seconds); MSE_true = mean MSE over repeats - reference noise^2",
        "timing": "seconds = fastest of the repeats (renderers interleaved), wall time of the render alone: "
                  "caustic stats pass_seconds.render; mitsuba mi.render until the image is in numpy, after one "
                  "untimed warm-up render per spp (first_render_seconds: JIT compile or kernel-cache load). "
                  "cpu_seconds (informative only, shows contention): caustic whole process incl. start-up "
                  "(getrusage), mitsuba process_time around its mi.render calls",
        "load_average_before_after": [load_before, load_after],
        "idle_wait": {"threshold": args.idle_threshold, "max_wait_seconds": args.idle_max_wait,
                      "max_wait_total_seconds": args.idle_max_wait_total,
                      "waited_seconds": waited[0]},
        "machine": {"cpus": ncores, "threads_both": threads, "cpu": cpu_model(), "python": platform.python_version()},
        "mitsuba": {"version": mi.__version__, "drjit": dr.__version__, "variant": mi.variant(),
                    "integrator": "path max_depth -1 (rr_depth 5)",
                    "sampler": "independent (row mitsuba); mitsuba-<name> rows: that sampler",
                    "spp_per_mi_render_call": per_pass, "one_call_render_at_top_spp": one_call,
                    "libllvm": os.environ.get("DRJIT_LIBLLVM_PATH"), "scene_load_seconds": mitsuba_load},
        "caustic": {"binary": os.path.relpath(caustic.source, REPO), "method": "path (max-depth 1024, rr-depth 3; a row's +flag=value items add to or override these)",
                    **git_state()},
        "reference": ref_info,
        "checks": checks,
        "summary": {n: {str(k): v for k, v in per.items()} for n, per in summary.items()},
        "ratio_caustic_over_mitsuba": {n: {str(k): v for k, v in per.items()} for n, per in ratios.items()},
        "best_caustic_over_best_mitsuba": {str(k): v for k, v in best.items()},
        "runs": {n: {str(k): v for k, v in per.items()} for n, per in runs.items()},
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    with open(args.output, "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")
    print(f"wrote {os.path.relpath(os.path.abspath(args.output), REPO)}")
    if not ok:
        die("the conversion check failed: Mitsuba does not render the same scene as the reference")


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    main()
