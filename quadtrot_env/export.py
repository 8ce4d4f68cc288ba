"""Agents for deployment: one ONNX graph from the raw observation to the action (``quadtrot export``).

:func:`export_onnx` writes what an agent (see :mod:`quadtrot_env.agents`) does in
``predict(obs, deterministic=True)`` as one ONNX graph that needs neither torch nor SB3:

1. the VecNormalize observation normalisation, in float64 as SB3 computes it:
   ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``, then float32 (left out for an
   agent trained without normalisation);
2. the policy network's deterministic action: for PPO the Gaussian mean (the actor MLP and
   ``action_net``), for SAC ``tanh`` of the actor's mean;
3. what SB3's ``predict`` does to it: PPO clips the mean to the action space (or, with
   ``squash_output``, squashes with ``tanh`` and rescales); SAC rescales ``[-1, 1]`` to
   ``[low, high]``.

The graph takes ``observation`` (``[batch, obs_dim]``, the observation space's dtype: float64 for
the quadtrot envs) and gives ``action`` (``[batch, act_dim]``, float32). It is built node by node
from the network's ``Linear`` and activation layers (no tracing), so an MLP policy of any width and
depth exports; other layers are refused by name. The file's metadata say which env it acts in
(``quadtrot.env_id``, ``quadtrot.env_kwargs``), so :func:`load_onnx_policy` gives a policy with
SB3's ``predict`` that runs where the agent ran.

Needs the ``export`` extra (``pip install 'quadtrot[export]'``: onnx, onnxruntime); exporting also
needs the ``rl`` extra to load the agent, running an exported file only onnxruntime and numpy.
"""

from __future__ import annotations

import importlib.util
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env.agents import Agent, load_agent

EXPORT_EXTRA_MODULES = ("onnx", "onnxruntime")
"""What the ``export`` extra installs (``pip install 'quadtrot[export]'``)."""
OPSET = 17
"""The ONNX opset of the exported graphs (onnxruntime ≥ 1.14 runs it)."""
INPUT = "observation"
OUTPUT = "action"
BATCH = "batch"
"""The name of the graph's free batch dimension."""
META_ENV_ID = "quadtrot.env_id"
META_ENV_KWARGS = "quadtrot.env_kwargs"
META_ALGO = "quadtrot.algo"
META_SOURCE = "quadtrot.source"
CHECK_SAMPLES = 256
"""Observations :func:`export_onnx` runs through both the agent and the file to check them."""
CHECK_SEED = 0
CHECK_SPREAD = 3.0
"""The check's observations: the normalisation mean plus this many standard deviations times a
standard normal draw (uniform in the observation box for an agent without statistics)."""
TOLERANCE = 1e-5
"""Largest action difference (agent vs file) an export may show; more is an error."""
OBS_DTYPES = {np.dtype(np.float32): 1, np.dtype(np.float64): 11}
"""Observation dtypes the graph takes, by numpy dtype: ONNX's FLOAT and DOUBLE element types."""


def missing_export_extra() -> list[str]:
    """The modules of the ``export`` extra that are not installed."""
    return [name for name in EXPORT_EXTRA_MODULES if importlib.util.find_spec(name) is None]


def require_export_extra(what: str) -> None:
    """An ImportError with the install hint where the ``export`` extra that ``what`` needs is missing."""
    missing = missing_export_extra()
    if missing:
        raise ImportError(
            f"{what} needs the 'export' extra: pip install 'quadtrot[export]' (missing: {', '.join(missing)})"
        )


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_onnx` wrote: the file, the agent's algorithm and env, the graph's sizes,
    and the largest action difference between the agent and the file on the check's observations."""

    path: Path
    algo: str
    env_id: str
    obs_dim: int
    act_dim: int
    normalized: bool
    max_abs_diff: float
    checked: int


class _Graph:
    """An ONNX graph under construction: constants and nodes, each output named in order."""

    def __init__(self) -> None:
        self.nodes: list[Any] = []
        self.initializers: list[Any] = []

    def const(self, array: np.ndarray) -> str:
        from onnx import numpy_helper

        name = f"c{len(self.initializers)}"
        self.initializers.append(numpy_helper.from_array(np.ascontiguousarray(array), name))
        return name

    def op(self, op_type: str, *inputs: str, **attrs: Any) -> str:
        from onnx import helper

        out = f"n{len(self.nodes)}_{op_type.lower()}"
        self.nodes.append(helper.make_node(op_type, list(inputs), [out], **attrs))
        return out


def _algo(agent: Agent) -> str:
    """``"ppo"`` or ``"sac"`` from the agent's policy class; a ValueError naming any other."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    if isinstance(agent.model.policy, SACPolicy):
        return "sac"
    if isinstance(agent.model.policy, ActorCriticPolicy):
        return "ppo"
    raise ValueError(
        f"cannot export a {type(agent.model).__name__} agent with a {type(agent.model.policy).__name__}: "
        "only PPO and SAC policies are supported"
    )


def _check_spaces(agent: Agent) -> None:
    from gymnasium import spaces

    obs_space, act_space = agent.model.observation_space, agent.model.action_space
    if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1 or obs_space.dtype not in OBS_DTYPES:
        raise ValueError(f"cannot export a policy on observation space {obs_space}: only flat float Box spaces")
    if not isinstance(act_space, spaces.Box) or len(act_space.shape) != 1:
        raise ValueError(f"cannot export a policy on action space {act_space}: only flat Box spaces")


def _normalize(graph: _Graph, agent: Agent, obs: str) -> str:
    """The VecNormalize step in float64 (as SB3's numpy), then float32 for the network."""
    from onnx import TensorProto

    x = graph.op("Cast", obs, to=TensorProto.DOUBLE)
    if agent.obs_rms is not None:
        mean = np.asarray(agent.obs_rms.mean, dtype=np.float64)
        std = np.sqrt(np.asarray(agent.obs_rms.var, dtype=np.float64) + agent.epsilon)
        x = graph.op("Div", graph.op("Sub", x, graph.const(mean)), graph.const(std))
        clip = np.float64(agent.clip_obs)
        x = graph.op("Clip", x, graph.const(-clip), graph.const(clip))
    return graph.op("Cast", x, to=TensorProto.FLOAT)


def _activation(graph: _Graph, layer: Any, x: str) -> str:
    """One activation layer as its ONNX op; a ValueError naming a layer that has none here."""
    from torch import nn

    if isinstance(layer, nn.Identity | nn.Flatten):
        return x
    simple = {nn.Tanh: "Tanh", nn.ReLU: "Relu", nn.Sigmoid: "Sigmoid"}
    for cls, op_type in simple.items():
        if isinstance(layer, cls):
            return graph.op(op_type, x)
    if isinstance(layer, nn.ELU):
        return graph.op("Elu", x, alpha=float(layer.alpha))
    if isinstance(layer, nn.LeakyReLU):
        return graph.op("LeakyRelu", x, alpha=float(layer.negative_slope))
    raise ValueError(
        f"cannot export layer {layer!r}: only Linear, Tanh, ReLU, ELU, LeakyReLU, Sigmoid and Identity layers"
    )


def _mlp(graph: _Graph, layers: list[Any], x: str) -> str:
    """``Linear`` layers as ``Gemm`` (``x @ W.T + b``), activations as their ops."""
    from torch import nn

    for layer in layers:
        if isinstance(layer, nn.Linear):
            weight = layer.weight.detach().cpu().numpy().astype(np.float32)
            bias = np.zeros(layer.out_features, np.float32) if layer.bias is None else layer.bias.detach().cpu().numpy()
            x = graph.op("Gemm", x, graph.const(weight), graph.const(bias.astype(np.float32)), transB=1)
        else:
            x = _activation(graph, layer, x)
    return x


def _check_flatten(extractor: Any) -> None:
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if not isinstance(extractor, FlattenExtractor):
        raise ValueError(f"cannot export features extractor {type(extractor).__name__}: only FlattenExtractor")


def _rescale(graph: _Graph, agent: Agent, squashed: str) -> str:
    """SB3's ``unscale_action``: ``low + 0.5 * (a + 1) * (high - low)``, in float32."""
    low = agent.model.action_space.low.astype(np.float32)
    high = agent.model.action_space.high.astype(np.float32)
    half = graph.op("Mul", graph.const(np.float32(0.5)), graph.op("Add", squashed, graph.const(np.float32(1.0))))
    return graph.op("Add", graph.const(low), graph.op("Mul", half, graph.const(high - low)))


def _clip_to_space(graph: _Graph, agent: Agent, action: str) -> str:
    low = agent.model.action_space.low.astype(np.float32)
    high = agent.model.action_space.high.astype(np.float32)
    return graph.op("Max", graph.op("Min", action, graph.const(high)), graph.const(low))


def _policy_action(graph: _Graph, agent: Agent, algo: str, features: str) -> str:
    """The deterministic action of the PPO or SAC policy, as SB3's ``predict`` returns it."""
    policy = agent.model.policy
    if algo == "sac":
        _check_flatten(policy.actor.features_extractor)
        mean = _mlp(graph, [*policy.actor.latent_pi, policy.actor.mu], features)
        return _rescale(graph, agent, graph.op("Tanh", mean))
    _check_flatten(policy.pi_features_extractor)
    mean = _mlp(graph, [*policy.mlp_extractor.policy_net, policy.action_net], features)
    if policy.squash_output:
        return _rescale(graph, agent, graph.op("Tanh", mean))
    return _clip_to_space(graph, agent, mean)


def agent_graph(agent: Agent, source: str = "") -> Any:
    """The ONNX model (``onnx.ModelProto``, checked) of ``agent``'s deterministic action."""
    import onnx
    from onnx import TensorProto, helper

    algo = _algo(agent)
    _check_spaces(agent)
    obs_space, act_space = agent.model.observation_space, agent.model.action_space
    graph = _Graph()
    action = _policy_action(graph, agent, algo, _normalize(graph, agent, INPUT))
    graph.nodes.append(helper.make_node("Identity", [action], [OUTPUT]))
    inputs = [helper.make_tensor_value_info(INPUT, OBS_DTYPES[obs_space.dtype], [BATCH, obs_space.shape[0]])]
    outputs = [helper.make_tensor_value_info(OUTPUT, TensorProto.FLOAT, [BATCH, act_space.shape[0]])]
    body = helper.make_graph(graph.nodes, f"quadtrot_{algo}_policy", inputs, outputs, graph.initializers)
    model = helper.make_model(body, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="quadtrot")
    meta = {
        META_ENV_ID: agent.env_id,
        META_ENV_KWARGS: json.dumps(agent.env_kwargs),
        META_ALGO: algo,
        META_SOURCE: source,
    }
    helper.set_model_props(model, meta)
    onnx.checker.check_model(model, full_check=True)
    return model


def check_observations(agent: Agent, n: int = CHECK_SAMPLES, seed: int = CHECK_SEED) -> np.ndarray:
    """``n`` seeded observations around the agent's normalisation statistics (see :data:`CHECK_SPREAD`)."""
    rng = np.random.default_rng(seed)
    space = agent.model.observation_space
    if agent.obs_rms is None:
        return rng.uniform(space.low, space.high, size=(n, space.shape[0])).astype(space.dtype)
    std = np.sqrt(agent.obs_rms.var + agent.epsilon)
    return (agent.obs_rms.mean + CHECK_SPREAD * std * rng.standard_normal((n, space.shape[0]))).astype(space.dtype)


def max_abs_diff(agent: Agent, policy: OnnxPolicy, observations: np.ndarray) -> float:
    """The largest action difference between ``agent.predict`` and ``policy.predict`` (both
    deterministic) on a batch of raw observations."""
    expected, _ = agent.predict(observations, deterministic=True)
    got, _ = policy.predict(observations, deterministic=True)
    return float(np.max(np.abs(np.asarray(expected, np.float64) - np.asarray(got, np.float64))))


def export_onnx(agent_path: str | Path, out: str | Path) -> ExportResult:
    """Write the agent at ``agent_path`` (an agent or run folder or model zip, see
    :mod:`quadtrot_env.agents`) to the ONNX file ``out``, and check the file against the agent on
    :data:`CHECK_SAMPLES` observations (a ValueError if they differ by more than :data:`TOLERANCE`).
    Loading the agent unpickles Python objects: trusted files only."""
    import onnx

    require_export_extra("exporting an agent to ONNX")
    out = Path(out)
    if out.suffix != ".onnx":
        raise ValueError(f"the export file must end in .onnx; got {str(out)!r}")
    if out.is_dir():
        raise ValueError(f"the export file {str(out)!r} is a folder; give a file name")
    agent = load_agent(agent_path)
    model = agent_graph(agent, source=str(agent_path))
    out.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(model, str(out))
    observations = check_observations(agent)
    diff = max_abs_diff(agent, load_onnx_policy(out), observations)
    if not diff <= TOLERANCE:
        raise ValueError(f"{out}: its actions differ from the agent's by {diff:.3g} (more than {TOLERANCE:g})")
    space = agent.model.observation_space
    return ExportResult(
        path=out,
        algo=_algo(agent),
        env_id=agent.env_id,
        obs_dim=int(space.shape[0]),
        act_dim=int(agent.model.action_space.shape[0]),
        normalized=agent.obs_rms is not None,
        max_abs_diff=diff,
        checked=len(observations),
    )


class OnnxPolicy:
    """An exported agent behind SB3's ``predict`` (deterministic only), on onnxruntime's CPU.

    Attributes:
        path: the ONNX file.
        env_id: the env the agent was trained on (make it with ``env_kwargs``).
        env_kwargs: the agent's ``gymnasium.make`` kwargs.
        algo: ``"ppo"`` or ``"sac"``.
    """

    def __init__(self, path: Path, session: Any, meta: dict[str, str]) -> None:
        self.path = path
        self.session = session
        self.env_id: str = meta[META_ENV_ID]
        self.env_kwargs: dict[str, Any] = json.loads(meta.get(META_ENV_KWARGS, "{}"))
        self.algo: str = meta.get(META_ALGO, "")
        graph_input = session.get_inputs()[0]
        self._obs_dtype = np.float64 if graph_input.type == "tensor(double)" else np.float32

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The action(s) for one observation (``[obs_dim]``) or a batch (``[n, obs_dim]``)."""
        if not deterministic:
            raise ValueError(f"{self.path}: an exported policy acts deterministically; got deterministic=False")
        obs = np.asarray(observation, dtype=self._obs_dtype)
        batch = obs[None] if obs.ndim == 1 else obs
        action = self.session.run([OUTPUT], {INPUT: batch})[0]
        return (action[0] if obs.ndim == 1 else action), state


def load_onnx_policy(path: str | Path) -> OnnxPolicy:
    """An ONNX file written by :func:`export_onnx` as a policy; a FileNotFoundError or ValueError
    naming the file where it is missing, not ONNX, or not a quadtrot export."""
    require_export_extra("running an ONNX policy")
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"ONNX policy not found: {path}")
    try:
        session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types for unreadable files
        raise ValueError(f"{path}: not a readable ONNX model ({type(exc).__name__})") from None
    meta = dict(session.get_modelmeta().custom_metadata_map)
    names = ([i.name for i in session.get_inputs()], [o.name for o in session.get_outputs()])
    if META_ENV_ID not in meta or names != ([INPUT], [OUTPUT]):
        raise ValueError(f"{path}: not a policy written by quadtrot export (no {META_ENV_ID} metadata or other I/O)")
    return OnnxPolicy(path, session, meta)
