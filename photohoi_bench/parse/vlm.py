"""A VLM task parser over the OpenAI-compatible chat-completions API (paper Eq. vlm_parse).

``(O_task, tau) = VLM(I, g)``: the photo ``I`` (a base64 PNG data URL) and the instruction ``g``
go to any server that speaks ``POST {endpoint}/chat/completions`` (Gemini's OpenAI-compatible
endpoint, vLLM, Ollama, llama.cpp's server, OpenAI). The request carries a JSON Schema for the
reply (``response_format: {"type": "json_schema", ...}``) whose object fields are an ``enum`` of
the recovered scene's instance ids, so that the VLM grounds the task in what scene recovery found.

The reply is checked in three layers before it becomes a :class:`~photohoi_bench.core.types.TaskSpec`:

1. it is JSON (a Markdown code fence around it is tolerated);
2. it matches the schema (:func:`task_reply_schema`; servers that ignore ``response_format``
   are caught here);
3. every object it names is an instance of the scene, and the task is consistent
   (:meth:`TaskSpec.validate`: a goal for every relation but ``lifted``, goal != interaction).

A reply that fails a layer is sent back with the reason and the VLM is asked again, at most
``max_attempts`` times in all. Transport failures (timeouts, refused connections, HTTP 429 and
5xx) are retried with exponential backoff (``Retry-After`` honoured up to ``max_backoff_s``);
other HTTP errors (400, 401, 404) are not retried. When all attempts fail the parser falls back
to the offline parser ``fallback`` if one is configured, else raises :class:`VLMError` (a
:class:`~photohoi_bench.core.errors.ParseError`).

The API key is read from the environment variable named by ``api_key_env`` when a request is
made; it is never stored on the parser, logged, or put into a ``repr`` or an error message.

Only the standard library is used (``urllib``), so this parser needs no optional extra.
"""

from __future__ import annotations

import base64
import io
import json
import logging
import os
import re
import socket
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from photohoi_bench.core.errors import ParseError, SchemaError
from photohoi_bench.core.types import ACTIONS, GOAL_FREE_RELATIONS, RELATIONS, Scene, TaskSpec
from photohoi_bench.parse.contract import ParseResult, TaskParser, get_parser

logger = logging.getLogger(__name__)

__all__ = ["VLMConfig", "VLMError", "VLMTaskParser", "task_reply_schema", "build_messages", "encode_image_data_url"]

#: environment variables that configure ``vlm-v1`` when no argument is given
ENDPOINT_ENV = "PHOTOHOI_VLM_ENDPOINT"
MODEL_ENV = "PHOTOHOI_VLM_MODEL"
DEFAULT_API_KEY_ENV = "PHOTOHOI_VLM_API_KEY"

SYSTEM_PROMPT = (
    "You ground a household manipulation instruction in a photo of a table. "
    "Reply with one JSON object only, matching the given JSON schema. "
    "action: one of {actions}. relation: one of {relations} (left/right/front/behind as seen in the photo; "
    "'lifted' for picking something up, with goal_object null). "
    "interaction_object: the instance the hand moves. goal_object: the instance the relation refers to, or null. "
    "task_objects: every instance the task needs, interaction and goal object first. "
    "Use only the instance ids listed by the user."
)


class VLMError(ParseError):
    """The VLM could not produce a valid task (transport error or invalid replies), no fallback."""


@dataclass(frozen=True)
class VLMConfig:
    """How to reach the VLM. The key itself is never held: ``api_key_env`` names the variable.

    endpoint: base URL up to and including the API version, e.g. ``http://127.0.0.1:8000/v1``
    or ``https://generativelanguage.googleapis.com/v1beta/openai``; ``/chat/completions`` is
    appended. model: the served model name. api_key_env: the environment variable with the key
    (unset or empty = no ``Authorization`` header, as local servers need). timeout_s: per request.
    max_attempts: requests in all (transport retries and re-asks after invalid replies).
    backoff_s, backoff_factor, max_backoff_s: the wait before retry k is
    ``min(max_backoff_s, backoff_s * backoff_factor**k)`` (or ``Retry-After``, capped).
    fallback: registered parser id used when every attempt failed (None = raise).
    max_image_side: the photo is downscaled so that its longer side is at most this (pixels).
    """

    endpoint: str
    model: str
    api_key_env: str = DEFAULT_API_KEY_ENV
    timeout_s: float = 30.0
    max_attempts: int = 3
    backoff_s: float = 0.5
    backoff_factor: float = 2.0
    max_backoff_s: float = 8.0
    fallback: str | None = None
    temperature: float = 0.0
    max_image_side: int = 1024
    extra_headers: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.endpoint or not re.match(r"^https?://", self.endpoint):
            raise SchemaError(f"VLMConfig.endpoint: expected an http(s) URL, got {self.endpoint!r}")
        if not self.model:
            raise SchemaError("VLMConfig.model: must be a non-empty model name")
        if self.max_attempts < 1:
            raise SchemaError(f"VLMConfig.max_attempts: must be >= 1, got {self.max_attempts}")
        if self.timeout_s <= 0:
            raise SchemaError(f"VLMConfig.timeout_s: must be positive, got {self.timeout_s}")
        if any(k.lower() == "authorization" for k in self.extra_headers):
            raise SchemaError("VLMConfig.extra_headers: pass the key through api_key_env, not a header")

    @property
    def url(self) -> str:
        return self.endpoint.rstrip("/") + "/chat/completions"


# ---------------------------------------------------------------------------------------------
# Request
# ---------------------------------------------------------------------------------------------
def task_reply_schema(instance_ids: list[str] | tuple[str, ...]) -> dict:
    """The JSON Schema of a reply (Eq. vlm_parse: O_task and tau = (a, o_int, o_goal, r))."""
    ids = list(instance_ids)
    return {
        "type": "object",
        "additionalProperties": False,
        "required": ["action", "interaction_object", "goal_object", "relation", "task_objects"],
        "properties": {
            "action": {"type": "string", "enum": list(ACTIONS)},
            "interaction_object": {"type": "string", "enum": ids},
            "goal_object": {"anyOf": [{"type": "string", "enum": ids}, {"type": "null"}]},
            "relation": {"type": "string", "enum": list(RELATIONS)},
            "task_objects": {"type": "array", "items": {"type": "string", "enum": ids}, "minItems": 1},
        },
    }


def encode_image_data_url(image: np.ndarray, max_side: int = 1024) -> str:
    """(H, W, 3) uint8 -> ``data:image/png;base64,...`` (downscaled to ``max_side``)."""
    from PIL import Image

    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4) or arr.dtype != np.uint8:
        raise SchemaError(f"image: expected an (H, W, 3) uint8 array, got {arr.shape} {arr.dtype}")
    img = Image.fromarray(arr[..., :3])
    if max(img.size) > max_side:
        f = max_side / max(img.size)
        img = img.resize((max(1, round(img.width * f)), max(1, round(img.height * f))), Image.BILINEAR)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _object_lines(scene: Scene) -> str:
    from photohoi_bench.objects import get_object

    lines = []
    for o in scene.objects:
        try:
            name = get_object(o.object_id).display_name if not o.object_id.startswith("mesh:") else "object"
        except Exception:  # noqa: BLE001 - a description only; an unknown id still gets listed
            name = o.object_id
        desc = ", ".join(x for x in (name, o.color, *o.attributes.values()) if x)
        lines.append(f"- {o.instance_id}: {desc}")
    return "\n".join(lines)


def build_messages(instruction: str, scene: Scene, image_url: str | None) -> list[dict]:
    """The chat messages: the system prompt, then the instruction, the instance list and the photo."""
    text = f"Instruction: {instruction}\nObjects in the photo (instance id: description):\n{_object_lines(scene)}"
    content: list[dict] = [{"type": "text", "text": text}]
    if image_url is not None:
        content.append({"type": "image_url", "image_url": {"url": image_url}})
    system = SYSTEM_PROMPT.format(actions=", ".join(ACTIONS), relations=", ".join(RELATIONS))
    return [{"role": "system", "content": system}, {"role": "user", "content": content}]


# ---------------------------------------------------------------------------------------------
# Reply validation
# ---------------------------------------------------------------------------------------------
class _InvalidReply(Exception):
    """A reply that the VLM is asked to correct (the message goes back to it)."""


def _strip_fence(text: str) -> str:
    m = re.match(r"^\s*```(?:json)?\s*(.*?)\s*```\s*$", text, re.S)
    return m.group(1) if m else text


def validate_reply(content: str, scene: Scene) -> TaskSpec:
    """Reply text -> TaskSpec; raises _InvalidReply naming what is wrong (see the module doc)."""
    import jsonschema

    try:
        data = json.loads(_strip_fence(content))
    except json.JSONDecodeError as exc:
        raise _InvalidReply(f"the reply is not valid JSON ({exc.msg} at position {exc.pos})") from None
    ids = [o.instance_id for o in scene.objects]
    # Names outside the photo get their own message (the schema would only say "not one of").
    if isinstance(data, dict):
        named = [data.get("interaction_object"), data.get("goal_object"), *(data.get("task_objects") or [])]
        unknown = [n for n in named if isinstance(n, str) and n not in ids]
        if unknown:
            raise _InvalidReply(f"object(s) {sorted(set(unknown))} are not in the photo (objects: {', '.join(ids)})")
    errors = sorted(jsonschema.Draft202012Validator(task_reply_schema(ids)).iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        where = "/".join(str(p) for p in errors[0].absolute_path) or "reply"
        raise _InvalidReply(f"the reply does not match the schema: {where}: {errors[0].message}")
    goal = data["goal_object"]
    if data["relation"] in GOAL_FREE_RELATIONS:
        goal = None
    task_objects = [data["interaction_object"]] + ([goal] if goal else []) + list(data["task_objects"])
    try:
        return TaskSpec(
            action=data["action"],
            interaction_object=data["interaction_object"],
            relation=data["relation"],
            goal_object=goal,
            task_objects=tuple(dict.fromkeys(task_objects)),
        )
    except SchemaError as exc:
        raise _InvalidReply(f"the task is inconsistent: {exc}") from None


# ---------------------------------------------------------------------------------------------
# Transport
# ---------------------------------------------------------------------------------------------
class _Transient(Exception):
    """A transport failure worth retrying; ``retry_after`` in seconds when the server said so."""

    def __init__(self, message: str, retry_after: float | None = None) -> None:
        super().__init__(message)
        self.retry_after = retry_after


def _redact(text: str, secret: str | None) -> str:
    return text.replace(secret, "***") if secret else text


class VLMTaskParser(TaskParser):
    """The VLM parser (registry id ``vlm-v1``).

    Args:
        config: a :class:`VLMConfig`; or give ``endpoint``/``model`` (and any other
            :class:`VLMConfig` field) as keywords. Without either, ``$PHOTOHOI_VLM_ENDPOINT``
            and ``$PHOTOHOI_VLM_MODEL`` are used.
        sleep: the wait function between retries (tests pass a recorder).
    """

    name = "vlm-v1"

    def __init__(self, config: VLMConfig | None = None, *, sleep: Callable[[float], None] = time.sleep, **kwargs) -> None:
        if config is None:
            kwargs.setdefault("endpoint", os.environ.get(ENDPOINT_ENV, ""))
            kwargs.setdefault("model", os.environ.get(MODEL_ENV, ""))
            if not kwargs["endpoint"]:
                raise SchemaError(f"vlm-v1: no endpoint (pass endpoint=... or set ${ENDPOINT_ENV})")
            config = VLMConfig(**kwargs)
        elif kwargs:
            raise SchemaError(f"vlm-v1: give either a config or keyword fields, not both ({sorted(kwargs)})")
        self.config = config
        self._sleep = sleep

    def __repr__(self) -> str:
        c = self.config
        return f"VLMTaskParser(endpoint={c.endpoint!r}, model={c.model!r}, api_key_env={c.api_key_env!r}, fallback={c.fallback!r})"

    # -- public ---------------------------------------------------------------------------
    def parse(self, instruction: str, scene: Scene, image: np.ndarray | None = None) -> TaskSpec:
        """Eq. vlm_parse through the VLM; see the module docstring for validation and retries."""
        spec, message = self._ask(instruction, scene, image)
        if spec is not None:
            return spec
        if self.config.fallback:
            logger.warning("%s; falling back to the %s parser", message, self.config.fallback)
            return get_parser(self.config.fallback).parse(instruction, scene, image)
        raise VLMError(message, candidates=tuple(o.instance_id for o in scene.objects))

    def analyse(self, instruction: str, scene: Scene, image: np.ndarray | None = None) -> ParseResult:
        """The VLM's task (it reports no confidence), or the fallback parser's analysis with the reason it was used."""
        spec, message = self._ask(instruction, scene, image)
        if spec is not None:
            goal = f" {spec.goal_object}" if spec.goal_object else ""
            why = f"{spec.action} {spec.interaction_object} {spec.relation}{goal}: read by the VLM {self.config.model!r} at {self.config.endpoint}"
            return ParseResult(spec, None, why + " (it reports no confidence)", (), self.name)
        if self.config.fallback:
            logger.warning("%s; falling back to the %s parser", message, self.config.fallback)
            result = get_parser(self.config.fallback).analyse(instruction, scene, image)
            return replace(result, explanation=f"{message}; read by {self.config.fallback} instead: {result.explanation}")
        raise VLMError(message, candidates=tuple(o.instance_id for o in scene.objects))

    def _ask(self, instruction: str, scene: Scene, image: np.ndarray | None) -> tuple[TaskSpec | None, str]:
        """(the VLM's validated task, "") or (None, why it gave none) after the configured attempts."""
        if not scene.objects:
            raise ParseError(f"{instruction!r}: the scene has no objects to ground the task in")
        image_url = encode_image_data_url(image, self.config.max_image_side) if image is not None else None
        messages = build_messages(instruction, scene, image_url)
        ids = [o.instance_id for o in scene.objects]
        last_problem: Exception | str = "no attempt made"
        for attempt in range(self.config.max_attempts):
            if attempt:
                self._wait(attempt, getattr(last_problem, "retry_after", None))
            try:
                content = self._complete(messages, ids)
            except _Transient as exc:
                last_problem = exc
                logger.warning("vlm-v1: attempt %d/%d failed: %s", attempt + 1, self.config.max_attempts, exc)
                continue
            try:
                spec = validate_reply(content, scene)
            except _InvalidReply as exc:
                last_problem = exc
                logger.warning("vlm-v1: attempt %d/%d: invalid reply: %s", attempt + 1, self.config.max_attempts, exc)
                # Ask again with the reason, so that the VLM can correct itself.
                messages = messages + [
                    {"role": "assistant", "content": content[:4000]},
                    {"role": "user", "content": f"That reply is invalid: {exc}. Reply again with one JSON object matching the schema."},
                ]
                continue
            logger.info("vlm-v1: parsed %r -> %s", instruction, spec)
            return spec, ""
        return None, f"{instruction!r}: the VLM at {self.config.endpoint} gave no valid task in {self.config.max_attempts} attempt(s): {last_problem}"

    # -- internals ------------------------------------------------------------------------
    def _wait(self, attempt: int, retry_after: float | None) -> None:
        c = self.config
        delay = c.backoff_s * c.backoff_factor ** (attempt - 1)
        if retry_after is not None:
            delay = max(delay, retry_after)
        self._sleep(min(c.max_backoff_s, delay))

    def _complete(self, messages: list[dict], ids: list[str]) -> str:
        """One request; returns the reply text or raises _Transient / VLMError."""
        c = self.config
        body = {
            "model": c.model,
            "messages": messages,
            "temperature": c.temperature,
            "response_format": {"type": "json_schema", "json_schema": {"name": "task_spec", "strict": True, "schema": task_reply_schema(ids)}},
        }
        headers = {"Content-Type": "application/json", "Accept": "application/json", **c.extra_headers}
        key = os.environ.get(c.api_key_env, "") if c.api_key_env else ""
        if key:
            headers["Authorization"] = f"Bearer {key}"
        request = urllib.request.Request(c.url, data=json.dumps(body).encode("utf-8"), headers=headers, method="POST")
        try:
            with urllib.request.urlopen(request, timeout=c.timeout_s) as response:
                raw = response.read()
        except urllib.error.HTTPError as exc:
            detail = _redact(exc.read(500).decode("utf-8", "replace"), key)
            retry_after = _retry_after(exc.headers.get("Retry-After") if exc.headers else None)
            if exc.code == 429 or exc.code >= 500:
                raise _Transient(f"HTTP {exc.code} from {c.url}: {detail.strip()[:200]}", retry_after) from None
            raise VLMError(f"HTTP {exc.code} from {c.url} (not retried): {detail.strip()[:200]}") from None
        except (urllib.error.URLError, socket.timeout, TimeoutError, ConnectionError) as exc:
            reason = getattr(exc, "reason", exc)
            raise _Transient(f"no reply from {c.url} within {c.timeout_s:g} s ({_redact(str(reason), key)})") from None
        try:
            doc = json.loads(raw)
            content = doc["choices"][0]["message"]["content"]
        except (json.JSONDecodeError, KeyError, IndexError, TypeError):
            raise _Transient(f"{c.url} did not answer with a chat completion ({_redact(raw[:200].decode('utf-8', 'replace'), key)!r})") from None
        if not isinstance(content, str):
            raise _Transient(f"{c.url}: the completion has no text content")
        # A server may echo the key; nothing downstream (logs, errors, re-asks) may see it.
        return _redact(content, key)


def _retry_after(value: str | None) -> float | None:
    try:
        return max(0.0, float(value)) if value is not None else None
    except ValueError:
        return None
