"""Gemini's generateContent through the official ``google-genai`` SDK (the Gemini Developer API).

Images go as inline-bytes parts before the text of the first user turn. ``base_url`` overrides the
endpoint through the SDK's ``http_options`` (a proxy, or a local test server). The SDK's retries are
off (one attempt): ``client.py`` retries, so the count is ours. Thought parts are left out of the
reply text.
"""

from __future__ import annotations

import httpx2
from google import genai
from google.genai import errors, types

from collabot.vlm.providers.interface import ProviderError, VLMRequest, one_line, status_is_retryable


class GeminiGenerate:
    """A ``Provider`` speaking ``POST {base_url}/{api version}/models/{model}:generateContent``."""

    def __init__(self, api_key: str, base_url: str | None, timeout_s: float) -> None:
        options = types.HttpOptions(base_url=base_url, timeout=round(timeout_s * 1000),
                                    retry_options=types.HttpRetryOptions(attempts=1))
        self._client = genai.Client(api_key=api_key, vertexai=False, http_options=options)

    @staticmethod
    def contents(request: VLMRequest) -> list[types.Content]:
        """The request's turns as contents, the images on the first user turn."""
        contents = []
        for index, turn in enumerate(request.turns):
            images = request.images if index == 0 else ()
            parts = [types.Part.from_bytes(data=png, mime_type="image/png") for png in images]
            parts.append(types.Part.from_text(text=turn.text))
            contents.append(types.Content(role="model" if turn.role == "assistant" else "user", parts=parts))
        return contents

    def complete(self, request: VLMRequest) -> str:
        config = types.GenerateContentConfig(system_instruction=request.system or None,
                                             temperature=request.temperature,
                                             max_output_tokens=request.max_tokens, seed=request.seed)
        try:
            response = self._client.models.generate_content(model=request.model, contents=self.contents(request),
                                                            config=config)
        except errors.APIError as error:
            raise ProviderError(f"gemini: HTTP {error.code}: {one_line(error.message or str(error))}",
                                retryable=status_is_retryable(error.code), status=error.code) from None
        except httpx2.TransportError as error:  # timeouts and lost connections
            raise ProviderError(f"gemini: {error.__class__.__name__}: {one_line(str(error))}",
                                retryable=True) from None
        if not response.candidates or response.candidates[0].content is None:
            return ""
        parts = response.candidates[0].content.parts or []
        return "".join(part.text for part in parts if part.text and not part.thought)
