"""`kiterunner landmarks`: the ordered landmarks of navigation instructions."""

from __future__ import annotations

import argparse
import json
import sys

from kiterunner.errors import KiterunnerError


def _cmd_landmarks(args: argparse.Namespace) -> None:
    from kiterunner.language import InstructionParse, make_extractor

    options = {k: v for k, v in (("model", args.model), ("base_url", args.base_url), ("timeout_s", args.timeout))
               if v is not None}
    if args.backend == "offline" and options:
        raise KiterunnerError("--model, --base-url and --timeout apply to --backend openai only")
    extractor = make_extractor(args.backend, **options)

    if args.instruction is not None:
        result = extractor.parse_with_landmarks(args.instruction)
        if args.detail:
            print(json.dumps(result.to_json()), flush=True)
        else:
            print(json.dumps(result.phrases) if args.json else "\n".join(result.phrases), flush=True)
        return
    # One answer line per input line, so outputs stay aligned: a blank line or one without landmarks gives an
    # empty answer, and the second kind makes the command fail at the end.
    missing = []
    for number, line in enumerate(sys.stdin, start=1):
        result = InstructionParse(())
        if line.strip():
            result = extractor.parse(line.strip())
            if not result.landmarks:
                missing.append(number)
        if args.detail:
            print(json.dumps(result.to_json()), flush=True)
        elif args.json:
            print(json.dumps(result.phrases), flush=True)
        else:
            print(" | ".join(result.phrases), flush=True)
    if missing:
        raise KiterunnerError(f"{len(missing)} instruction(s) name no landmark: input line(s) "
                              f"{', '.join(map(str, missing))}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `landmarks` to the top-level parser."""
    p = sub.add_parser("landmarks", help="list the landmarks of a navigation instruction in travel order",
                       description="Print the landmarks of INSTRUCTION in travel order, one a line (with --json, "
                                   "one JSON list; with --detail, a JSON object that adds the landmarks to avoid "
                                   "and the surfaces to keep to). Without INSTRUCTION, read one instruction a line from standard "
                                   "input and print one line each (landmarks joined by ' | ', or a JSON list).")
    p.add_argument("instruction", nargs="?", help="the instruction; omit to read standard input")
    p.add_argument("--backend", choices=("offline", "openai"), default="offline",
                   help="offline rule-based parser (default) or an OpenAI-compatible LLM, configured by "
                        "KITERUNNER_LLM_BASE_URL, KITERUNNER_LLM_MODEL and OPENAI_API_KEY")
    p.add_argument("--json", action="store_true", help="print a JSON list per instruction")
    p.add_argument("--detail", action="store_true",
                   help="print the whole reading per instruction as JSON: the landmarks in order (name and "
                        "qualifier), the landmarks to avoid and the surfaces to keep to")
    p.add_argument("--model", help="LLM model name (openai backend)")
    p.add_argument("--base-url", help="OpenAI-compatible endpoint, e.g. http://localhost:11434/v1 (openai backend)")
    p.add_argument("--timeout", type=float, help="seconds to wait for the LLM (openai backend)")
    p.set_defaults(func=_cmd_landmarks)
