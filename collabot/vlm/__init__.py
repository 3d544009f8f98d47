"""Vision-language selection: prompts as files with the paper's ablation modules, and strict answer parsing."""
