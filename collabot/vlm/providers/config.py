"""Which model answers, how it is reached, and how hard to try: one YAML file under configs/vlm/.

The key itself is never in a config: ``api_key_env`` names the environment variable that holds it,
so config files, caches and logs can be shared without leaking it. ``temperature``, ``max_tokens``
and ``seed`` enter the cache digest; ``base_url``, timeouts, retries and concurrency do not (they
change how a reply is fetched, not what it says).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from collabot.options import StrictModel, apply_override, parse_override, read_yaml, validate

ModelKind = Literal["openai", "gemini", "anthropic"]
DEFAULT_KEY_ENV: dict[str, str] = {"openai": "OPENAI_API_KEY", "gemini": "GEMINI_API_KEY",
                                   "anthropic": "ANTHROPIC_API_KEY"}
"""The environment variable each provider kind reads its key from unless ``api_key_env`` says otherwise."""


class ProviderConfig(StrictModel):
    """One provider: its kind, model, endpoint and the limits the client enforces.

    ``kind: replay`` answers from the recording in ``cache_dir`` made by a run of kind ``replay_of``
    with the same model and sampling parameters; a request it has no recording for is an error.
    ``api_key_env: null`` means the endpoint needs no key (a local OpenAI-compatible server).
    """

    kind: Literal["openai", "gemini", "anthropic", "replay"]
    model: Annotated[str, Field(min_length=1)]
    replay_of: ModelKind | None = None
    base_url: str | None = None  # None: the SDK's public endpoint
    api_key_env: str | None = None  # filled from DEFAULT_KEY_ENV when the key is absent from the file
    temperature: Annotated[float, Field(ge=0.0, le=2.0)] = 0.0
    max_tokens: Annotated[int, Field(ge=1)] = 2048
    seed: int | None = 0
    timeout_s: Annotated[float, Field(gt=0)] = 120.0
    max_retries: Annotated[int, Field(ge=0, le=20)] = 4  # further tries after a retryable failure
    backoff_s: Annotated[float, Field(ge=0)] = 1.0  # wait before the first retry; doubles each time
    max_backoff_s: Annotated[float, Field(ge=0)] = 60.0
    max_concurrency: Annotated[int, Field(ge=1)] = 4  # calls in flight at once per kind and base_url
    cache_dir: str | None = None  # replies by request digest; for replay, the recording read
    log_dir: str | None = None  # one JSON file per attempt: request record, raw reply or error

    @model_validator(mode="before")
    @classmethod
    def _default_key_env(cls, data: Any) -> Any:
        if isinstance(data, dict) and "api_key_env" not in data and data.get("kind") in DEFAULT_KEY_ENV:
            return {**data, "api_key_env": DEFAULT_KEY_ENV[data["kind"]]}
        return data

    @model_validator(mode="after")
    def _replay_consistent(self) -> ProviderConfig:
        if self.kind == "replay":
            if self.replay_of is None:
                raise ValueError("kind replay needs replay_of: the kind (openai, gemini, anthropic) recorded")
            if self.cache_dir is None:
                raise ValueError("kind replay needs cache_dir: the folder holding the recording")
        elif self.replay_of is not None:
            raise ValueError(f"replay_of is only for kind replay, not {self.kind}")
        return self

    @property
    def digest_kind(self) -> str:
        """The provider kind that enters request digests: the recorded kind for a replay."""
        return self.replay_of if self.kind == "replay" else self.kind


def load_provider_config(path: Path | str, overrides: list[str] | tuple[str, ...] = ()) -> ProviderConfig:
    """Load and validate a provider YAML; ``overrides`` are ``key=value`` strings applied first.

    Raises:
        ConfigError: one line naming the file and the offending field.
    """
    data = read_yaml(Path(path))
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, keys, value)
    return validate(ProviderConfig, data, str(path))  # type: ignore[return-value]
