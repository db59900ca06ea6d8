"""Exports of a generated dataset for VLM trainers: LLaVA JSON, ShareGPT/Qwen-VL chat messages,
Hugging Face parquet; any coordinate dialect and answer style; train/val split by scene."""
