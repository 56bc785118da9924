"""A tiny, randomly initialised SmolVLM/Idefics3 folder (model + processor + tokenizer), written with
``save_pretrained`` exactly like real weights: what the tests and ``bench model --vlm tiny`` load
through the path a user's weights take. Built offline from a config; nothing is downloaded."""

from __future__ import annotations

from pathlib import Path

import torch

from tacforcing.server.model.hf_context import _transformers

# Idefics3's processor looks these up in the tokenizer.
_SPECIAL = [
    "<pad>",
    "<s>",
    "</s>",
    "<fake_token_around_image>",
    "<image>",
    "<end_of_utterance>",
    "<global-img>",
]
_SPECIAL += [f"<row_{i + 1}_col_{j + 1}>" for i in range(6) for j in range(6)]


def _byte_tokenizer():  # noqa: ANN202 - a transformers PreTrainedTokenizerFast
    """One token per byte (BPE without merges over the byte-level alphabet) plus the special tokens."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers

    vocab = {token: i for i, token in enumerate(_SPECIAL)}
    for char in sorted(pre_tokenizers.ByteLevel.alphabet()):
        vocab[char] = len(vocab)
    tok = Tokenizer(models.BPE(vocab=vocab, merges=[], unk_token="<pad>"))
    tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tok.decoder = decoders.ByteLevel()
    return _transformers().PreTrainedTokenizerFast(
        tokenizer_object=tok,
        pad_token="<pad>",
        bos_token="<s>",
        eos_token="</s>",
        additional_special_tokens=_SPECIAL[3:],
    )


def write_tiny_idefics3(
    folder: str | Path, image_size: int = 32, width: int = 32, layers: int = 2, seed: int = 0
) -> Path:
    """Save a tiny Idefics3 (vision: 1 layer, patch 8; text: Llama of ``layers`` layers) to ``folder``."""
    tf = _transformers()
    from transformers.models.idefics3.image_processing_pil_idefics3 import Idefics3ImageProcessorPil

    tokenizer = _byte_tokenizer()
    patch, scale = 8, 2
    config = tf.Idefics3Config(
        vision_config=dict(
            hidden_size=width,
            intermediate_size=2 * width,
            num_hidden_layers=1,
            num_attention_heads=2,
            image_size=image_size,
            patch_size=patch,
        ),
        text_config=dict(
            model_type="llama",
            vocab_size=len(tokenizer),
            hidden_size=width,
            intermediate_size=2 * width,
            num_hidden_layers=layers,
            num_attention_heads=2,
            num_key_value_heads=1,
            max_position_embeddings=1024,
            pad_token_id=tokenizer.pad_token_id,
        ),
        scale_factor=scale,
        image_token_id=tokenizer.convert_tokens_to_ids("<image>"),
        pad_token_id=tokenizer.pad_token_id,
    )
    torch.manual_seed(seed)
    model = tf.Idefics3ForConditionalGeneration(config)
    edge = {"longest_edge": image_size}
    images = Idefics3ImageProcessorPil(
        do_resize=True, size=edge, do_image_splitting=False, max_image_size=edge
    )
    processor = tf.Idefics3Processor(
        image_processor=images, tokenizer=tokenizer, image_seq_len=(image_size // patch) ** 2 // scale**2
    )
    out = Path(folder)
    model.save_pretrained(str(out))
    processor.save_pretrained(str(out))
    return out
