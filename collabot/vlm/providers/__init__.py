"""Vision-language model providers behind one interface: OpenAI (and compatible servers), Gemini,
Anthropic, and replay of recorded replies.

``provider_from_config(load_provider_config(path))`` gives a ``ProviderClient`` with caching,
retries, a concurrency limit and an exchange log; ``collabot.vlm.select`` runs a grasp selection
on it. SDKs are imported only when a provider of their kind is built.
"""

from collabot.vlm.providers.client import ProviderClient, provider_from_config
from collabot.vlm.providers.config import ProviderConfig, load_provider_config
from collabot.vlm.providers.digest import request_digest
from collabot.vlm.providers.interface import Provider, ProviderError, Turn, VLMRequest

__all__ = ["Provider", "ProviderClient", "ProviderConfig", "ProviderError", "Turn", "VLMRequest",
           "load_provider_config", "provider_from_config", "request_digest"]
