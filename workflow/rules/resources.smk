# What each job asks of a cluster (memory, minutes, CPUs, partition), computed from the config so that the
# requests follow the grid: frames per task (demos), bytes per frame of the feature cache (tokens x channels
# of the PVR, read from the cache itself once it exists), batch size, number of seeds, rollouts and steps.
# Every request is capped by config["cluster"] (max_cpus, max_mem_mb, max_runtime: your node's size), and a
# retried job (profile `retries`) asks for 1.5x the memory and 2x the minutes of its previous attempt.
#
# The rates behind the minutes are the CPU figures of bench/README.md (2-core machine, the slow end):
# demos 14 frames/s with shadows, ViT-B/16 features 6 frames/s, training 4.3 steps/s (TokenLearner at
# ViT-B size, the slowest pooling), evaluation 6 env-steps/s (ViT-B forward + render). They are upper
# bounds for a GPU node, whose own rates are unmeasured (bench/gpu.sh).
import math

CLUSTER = config["cluster"]
CPU_PARTITION = CLUSTER["cpu_partition"]
GPU_PARTITION = CLUSTER["gpu_partition"]

# one demo frame in the HDF5 file, uncompressed: RGB + int32 segmentation pair + state
_DEMO_FRAME_BYTES = config["image_size"] ** 2 * (3 + 8) + 512
# the largest feature cache frame of the paper's PVRs: ViT-B/14 at 224 px, (1 + 256) x 768 float16 tokens
# plus the global feature and the CLS attention (the real size is read from the cache when it exists)
_MAX_FEATURE_FRAME_BYTES = 257 * 768 * 2 + 768 * 4 + 12 * 257 * 2
# seconds per unit of work at the CPU rates above, with a 1.5x margin
_S_PER_DEMO_FRAME = 1.5 / 14
_S_PER_FEATURE_FRAME = 1.5 / 6
_S_PER_TRAIN_STEP = {
    "global": 1.5 / 190,
    "ss": 1.5 / 10,
    "tl": 1.5 / 4.3,
    "afa": 1.5 / 9,
}
_S_PER_ENV_STEP = 1.5 / 6


def demo_frames():
    """Upper bound of the frames of one task's demonstrations."""
    return config["demos"]["n_episodes"] * config["demos"]["max_steps"]


def _capped(key, value):
    # an int, a digit string (nested --config values arrive as strings) or None
    cap = CLUSTER[key]
    return int(value) if cap is None else int(min(value, int(cap)))


def CPUS(wildcards, threads):
    """CPUs of a job (cpus_per_task): its threads, capped by cluster.max_cpus."""
    return _capped("max_cpus", threads)


def mem_mb(fn):
    """A mem_mb resource from fn(wildcards, input) -> MB: +50% per retry, capped by cluster.max_mem_mb."""

    def resource(wildcards, input, attempt):
        return _capped(
            "max_mem_mb", math.ceil(fn(wildcards, input) * 1.5 ** (attempt - 1))
        )

    return resource


def runtime(fn):
    """A runtime resource (minutes) from fn(wildcards) -> seconds: 2x per retry, capped by cluster.max_runtime."""

    def resource(wildcards, attempt):
        return _capped(
            "max_runtime", math.ceil(5 + fn(wildcards) / 60) * 2 ** (attempt - 1)
        )

    return resource


def fixed_mem_mb(mb):
    return mem_mb(lambda wildcards, input: mb)


def fixed_runtime(minutes):
    return runtime(lambda wildcards: 60 * minutes)


def slurm_account():
    """The account of every job, or None (no -A; the plugin then submits without one)."""
    return CLUSTER["account"]


def _mb(nbytes):
    return nbytes / 1e6


def _feature_frame_bytes(input):
    """Bytes per frame of the feature cache: its real size once it exists, else the largest PVR's."""
    path = getattr(input, "features", None)
    if path and os.path.isfile(path):
        return os.path.getsize(path) / demo_frames()
    return _MAX_FEATURE_FRAME_BYTES


def _demos_mem(wildcards, input):
    return 1500 + _mb(demo_frames() * _DEMO_FRAME_BYTES)


def _demos_seconds(wildcards):
    d = config["demos"]
    return d["n_episodes"] * d["max_tries_factor"] * d["max_steps"] * _S_PER_DEMO_FRAME


def _features_mem(wildcards, input):
    # the model, one batch of images and its activations (ViT-B: ~30 MB an image with its attention maps);
    # frames are streamed from the demos file and tokens written as they come, never held all at once
    return 3000 + 32 * config["features"]["batch_size"]


def _features_seconds(wildcards):
    return demo_frames() * _S_PER_FEATURE_FRAME


def _train_mem(wildcards, input):
    # the whole feature cache in memory (float16 read, float32 batches), plus each seed's activations:
    # batch x tokens x channels float32, ~8 live copies through pooling and backward
    frame = _feature_frame_bytes(input)
    seeds = len(SEEDS) if config["train"]["multi_seed"] else 1
    batch = config["train"]["batch_size"]
    return 2000 + _mb(demo_frames() * frame) + _mb(seeds * batch * frame * 2 * 8)


def _train_seconds(wildcards):
    return (  # one seed per job
        config["train"]["steps"] * _S_PER_TRAIN_STEP.get(wildcards.pooling, 1.5 / 4.3)
    )


def _eval_mem(wildcards, input):
    # the PVR, and per lockstep environment a simulator, an offscreen renderer and its frames
    n_envs = config["evaluate"]["n_envs"]
    return 3000 + n_envs * (250 + _mb(config["image_size"] ** 2 * 3 * 64))


def _eval_seconds(wildcards):
    e = config["evaluate"]
    return (
        len(DOMAINS)
        * e["n_rollouts"]
        * e["max_steps"]
        * _S_PER_ENV_STEP  # one seed per job
    )


def _metrics_mem(wildcards, input):
    return 3000


def _metrics_seconds(wildcards):
    frames = (1 + len(DOMAINS)) * config["analysis"]["frames_per_domain"]
    return frames * 2 * _S_PER_FEATURE_FRAME  # one seed per job


DEMOS_MEM_MB = mem_mb(_demos_mem)
DEMOS_RUNTIME = runtime(_demos_seconds)
FEATURES_MEM_MB = mem_mb(_features_mem)
FEATURES_RUNTIME = runtime(_features_seconds)
TRAIN_MEM_MB = mem_mb(_train_mem)
TRAIN_RUNTIME = runtime(_train_seconds)
EVAL_MEM_MB = mem_mb(_eval_mem)
EVAL_RUNTIME = runtime(_eval_seconds)
METRICS_MEM_MB = mem_mb(_metrics_mem)
METRICS_RUNTIME = runtime(_metrics_seconds)
