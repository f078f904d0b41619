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


def _cmd_place_filter_train(args: argparse.Namespace) -> None:
    from kiterunner.language.place_filter import PlaceFilterConfig, train_place_filter
    from kiterunner.outputs import prepare_output_dir

    out = prepare_output_dir(args.out, "place filter")
    exclude = None
    if args.exclude_tuning_ids:
        lo, _, hi = args.exclude_tuning_ids.partition("-")
        try:
            exclude = (int(lo), int(hi or lo))
        except ValueError:
            raise KiterunnerError(f"--exclude-tuning-ids must be FIRST-LAST, got {args.exclude_tuning_ids!r}") from None
    config = PlaceFilterConfig(threshold=args.threshold, l2=args.l2)
    filt, record = train_place_filter(config, exclude_ids=exclude)
    record["command"] = " ".join(["kiterunner", "place-filter", "train", *sys.argv[3:]])
    filt.save_pretrained(out, record)
    print(f"place filter trained on {record['judged_landmarks']} judged landmarks ({record['kept_by_labels']} kept "
          f"by the labels) of {record['instructions']} instructions; written to {out}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `landmarks` and `place-filter` to the top-level parser."""
    pf = sub.add_parser("place-filter", help="the offline parser's learned filter of landmarks that name no "
                                             "known park object").add_subparsers(dest="place_filter_command",
                                                                                 required=True)
    t = pf.add_parser("train", help="train it on the instruction sets the parser was tuned on (seconds)")
    t.add_argument("--out", required=True, help="folder for model.safetensors, config.json and training.json")
    t.add_argument("--threshold", type=float, default=0.3, help="drop a judged landmark below this probability")
    t.add_argument("--l2", type=float, default=1e-3, help="L2 weight of the logistic regression")
    t.add_argument("--exclude-tuning-ids", help="leave these tuning-set ids out, FIRST-LAST (a held-out batch)")
    t.set_defaults(func=_cmd_place_filter_train)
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
