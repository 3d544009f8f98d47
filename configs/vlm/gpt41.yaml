# OpenAI GPT-4.1 through the chat completions API; the key is read from $OPENAI_API_KEY.
kind: openai
model: gpt-4.1
api_key_env: OPENAI_API_KEY
temperature: 0.0
max_tokens: 2048
seed: 0
timeout_s: 120
max_retries: 4
backoff_s: 2.0
max_concurrency: 4
cache_dir: .state/vlm/cache/gpt41  # replies by request digest: reruns are free, replay reads it
log_dir: .state/vlm/log/gpt41  # one JSON file per call: prompt, image digests, raw reply
