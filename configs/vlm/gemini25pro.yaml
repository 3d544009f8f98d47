# Gemini 2.5 Pro through the Gemini Developer API; the key is read from $GEMINI_API_KEY.
kind: gemini
model: gemini-2.5-pro
api_key_env: GEMINI_API_KEY
temperature: 0.0
max_tokens: 8192  # 2.5 Pro thinks before it answers, and thinking tokens count against this
seed: 0
timeout_s: 180
max_retries: 4
backoff_s: 2.0
max_concurrency: 4
cache_dir: .state/vlm/cache/gemini25pro
log_dir: .state/vlm/log/gemini25pro
