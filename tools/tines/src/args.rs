//! The command line: clap's builder API (no derive, no colour: a fraction of the build
//! time), plus the flags a config file declares (`--plate`, `--seed`), which clap cannot
//! know in advance and which are split off before it parses.

use clap::{value_parser, Arg, ArgAction, ArgMatches, Command};

pub const ABOUT: &str = "Run, check and list behaviour trees of the tines framework.

Exit status: 0 the tree succeeded (or the command did its job), 1 the tree returned FAILURE
(or validate found problems), 2 bad input or usage, 3 the tick limit was reached, 4 a tick
overran the tick deadline, 128+N stopped by signal N after halting running nodes (130
SIGINT/Ctrl-C, 143 SIGTERM, 129 SIGHUP).

eval, collect and inspect are run by the tines-eval executable, found beside tines or else
on PATH.";

/// `--config`, `--plugin-path`, `--set`: every command that opens a session has them.
fn session_args(c: Command) -> Command {
    c.arg(
        Arg::new("config")
            .long("config")
            .value_name("FILE")
            .help("Services, plugins and plugin_path (e.g. config/sim.yaml)"),
    )
    .arg(
        Arg::new("plugin-path")
            .long("plugin-path")
            .value_name("DIR")
            .action(ArgAction::Append)
            .help("Also look for plugins in DIR (repeatable; or TINES_PLUGIN_PATH=a:b)"),
    )
    .arg(
        Arg::new("set")
            .long("set")
            .value_name("KEY=VALUE")
            .action(ArgAction::Append)
            .allow_hyphen_values(true)
            .help("Override one setting: services.NAME.config.KEY=VALUE (repeatable)"),
    )
    .after_help(
        "Flags the --config file declares under `flags:` work too, e.g. --plate FILE, --seed N.",
    )
}

fn tree_arg() -> Arg {
    Arg::new("tree")
        .value_name("TREE.yaml")
        .required(true)
        .help("The tree file")
}

fn run_args(c: Command) -> Command {
    c.arg(
        Arg::new("rate")
            .long("rate")
            .value_name("HZ")
            .value_parser(value_parser!(f64))
            .allow_negative_numbers(true)
            .help("Ticks per second [default: 20]"),
    )
    .arg(
        Arg::new("max-ticks")
            .long("max-ticks")
            .value_name("N")
            .value_parser(value_parser!(u64))
            .allow_negative_numbers(true)
            .help("Stop (halting running nodes) after N ticks"),
    )
}

pub fn cli() -> Command {
    Command::new("tines")
        .about(ABOUT)
        .subcommand_required(true)
        .arg_required_else_help(true)
        .subcommand(session_args(run_args(
            Command::new("run")
                .about("Tick the main tree until SUCCESS or FAILURE")
                .arg(tree_arg())
                .arg(
                    Arg::new("simulated-time")
                        .long("simulated-time")
                        .action(ArgAction::SetTrue)
                        .help("Advance the clock one period per tick instead of waiting"),
                )
                .arg(
                    Arg::new("tick-deadline")
                        .long("tick-deadline")
                        .value_name("SECONDS")
                        .value_parser(value_parser!(f64))
                        .allow_negative_numbers(true)
                        .help("Longest one tick may take before the robot is stopped and the run ends [default: the config's engine.tick_deadline_s, else 5]"),
                )
                .arg(
                    Arg::new("log")
                        .long("log")
                        .value_name("FILTER")
                        .help("Log filter for stderr, e.g. info or tines=debug (or RUST_LOG)"),
                )
                .arg(
                    Arg::new("trace-json")
                        .long("trace-json")
                        .value_name("FILE")
                        .help("Write node spans and events as JSON lines"),
                )
                .arg(
                    Arg::new("trace-chrome")
                        .long("trace-chrome")
                        .value_name("FILE")
                        .help("Write a Chrome trace (Perfetto, chrome://tracing)"),
                )
                .arg(
                    Arg::new("run-record")
                        .long("run-record")
                        .value_name("FILE")
                        .help("Write the run record (docs/run-record.md): tree, transitions, blackboard writes, events"),
                )
                .arg(
                    Arg::new("full-tensors")
                        .long("full-tensors")
                        .action(ArgAction::SetTrue)
                        .help("Record tensors whole in the run record (images too), not only shape and summary"),
                )
                .arg(
                    Arg::new("view")
                        .long("view")
                        .value_name("ADDR:PORT")
                        .help("Serve the live tree view at this address, e.g. 127.0.0.1:8765"),
                )
                .arg(
                    Arg::new("view-hold")
                        .long("view-hold")
                        .value_name("SECONDS")
                        .value_parser(value_parser!(f64))
                        .allow_negative_numbers(true)
                        .help("Keep serving the view this long after the run ends (Ctrl-C ends it sooner)"),
                ),
        )))
        .subcommand(
            Command::new("view")
                .about("Serve a recorded run (tines run --run-record) as a page to replay in a browser")
                .arg(
                    Arg::new("file")
                        .value_name("RUN-RECORD")
                        .required(true)
                        .help("A run record, or an eval job folder"),
                )
                .arg(
                    Arg::new("addr")
                        .long("addr")
                        .value_name("ADDR:PORT")
                        .default_value("127.0.0.1:8765")
                        .help("Where to serve the page"),
                )
                .arg(
                    Arg::new("export-json")
                        .long("export-json")
                        .value_name("FILE")
                        .help("Write the run's JSON-lines trace (what --trace-json writes) and exit"),
                )
                .arg(
                    Arg::new("export-chrome")
                        .long("export-chrome")
                        .value_name("FILE")
                        .help("Write the run's Chrome trace (what --trace-chrome writes) and exit"),
                ),
        )
        .subcommand(session_args(
            Command::new("validate")
                .about("Load without ticking or starting services; print every problem as file:line:col")
                .arg(tree_arg()),
        ))
        .subcommand(session_args(
            Command::new("show")
                .about("Print the tree")
                .arg(tree_arg())
                .arg(
                    Arg::new("format")
                        .long("format")
                        .value_parser(["text", "dot", "mermaid"])
                        .default_value("text")
                        .help("Output format"),
                ),
        ))
        .subcommand(session_args(
            Command::new("nodes")
                .about("List every node type (built-in and plugin) with its ports; starts no service")
                .arg(
                    Arg::new("format")
                        .long("format")
                        .value_parser(["text", "groot"])
                        .default_value("text")
                        .help("text, or groot: the TreeNodesModel XML Groot2 reads as a node palette"),
                )
                .arg(
                    Arg::new("no-btcpp-builtins")
                        .long("no-btcpp-builtins")
                        .action(ArgAction::SetTrue)
                        .help("With --format groot: leave out the types BehaviorTree.CPP registers itself"),
                ),
        ))
        .subcommand(session_args(
            Command::new("schema")
                .about("Print a JSON Schema of tree files (built-in and plugin nodes) for editors using yaml-language-server")
                .arg(out_arg()),
        ))
        .subcommand(session_args(
            Command::new("convert")
                .about("Convert a tree between tines YAML and BehaviorTree.CPP v4 XML")
                .arg(
                    Arg::new("file")
                        .value_name("FILE")
                        .required(true)
                        .help("FILE.xml (to YAML) or FILE.yaml (to XML)"),
                )
                .arg(
                    Arg::new("to")
                        .long("to")
                        .value_parser(["yaml", "xml"])
                        .help("Target format [default: the other one, by FILE's ending]"),
                )
                .arg(out_arg()),
        ))
        .subcommand(session_args(Command::new("plugins").about(
            "List the plugins found, their files, nodes and services; starts no service",
        )))
        .subcommand(
            Command::new("bench")
                .about("Measurements of the engine")
                .subcommand_required(true)
                .subcommand(
                    Command::new("engine")
                        .about("Engine per node-tick against bonsai-bt driven directly and BehaviorTree.CPP, side by side, with ratios; and a 100,000-node tree's peak memory")
                        .arg(
                            Arg::new("rounds")
                                .long("rounds")
                                .value_name("N")
                                .value_parser(value_parser!(u32))
                                .default_value("5")
                                .help("Interleaved rounds; medians are printed"),
                        )
                        .arg(
                            Arg::new("seconds")
                                .long("seconds")
                                .value_name("S")
                                .value_parser(value_parser!(f64))
                                .allow_negative_numbers(true)
                                .default_value("0.3")
                                .help("Time per measurement and round"),
                        )
                        .arg(
                            Arg::new("btcpp")
                                .long("btcpp")
                                .value_name("PROGRAM")
                                .help("BehaviorTree.CPP's side, built by tools/btcpp-bench/build.sh [default: $TINES_BTCPP_BENCH, else target/btcpp/btcpp-bench when built]"),
                        ),
                )
                .subcommand(
                    Command::new("tree-rss")
                        .hide(true)
                        .about("Load a Sequence of NODES AlwaysSuccess leaves, tick it once, print the peak RSS (for bench engine)")
                        .arg(
                            Arg::new("nodes")
                                .value_name("NODES")
                                .value_parser(value_parser!(usize))
                                .required(true),
                        ),
                )
                .subcommand(
                    Command::new("jitter")
                        .about("Measure tick-period jitter of a real-time loop")
                        .arg(
                            Arg::new("rate")
                                .long("rate")
                                .value_name("HZ")
                                .value_parser(value_parser!(f64))
            .allow_negative_numbers(true)
                                .default_value("1000"),
                        )
                        .arg(
                            Arg::new("seconds")
                                .long("seconds")
                                .value_name("S")
                                .value_parser(value_parser!(f64))
            .allow_negative_numbers(true)
                                .default_value("10"),
                        )
                        .arg(
                            Arg::new("spin-us")
                                .long("spin-us")
                                .value_name("US")
                                .value_parser(value_parser!(u64))
            .allow_negative_numbers(true)
                                .help("Spin this long before each deadline instead of sleeping"),
                        ),
                ),
        )
        .subcommand(eval_command())
        .subcommand(session_args(run_args(
            Command::new("collect")
                .about("Record a dataset: the tree once per (plate, seed); finished runs are skipped, unfinished ones recorded again; exit 1 when a run failed")
                .args_conflicts_with_subcommands(true)
                .subcommand_negates_reqs(true)
                .subcommand(
                    Command::new("merge")
                        .about("Merge recording shards into one dataset in the paper's layout, renumbered in the collection's order")
                        .arg(Arg::new("parts").value_name("PART_DIR").num_args(1..).required(true))
                        .arg(
                            Arg::new("dataset")
                                .long("dataset")
                                .value_name("DIR")
                                .required(true)
                                .help("The merged dataset (a new folder)"),
                        ),
                )
                .arg(Arg::new("shard").long("shard").value_name("i/n").help("Record only this share of the (seed, plate) runs"))
                .arg(
                    Arg::new("slurm")
                        .long("slurm")
                        .action(ArgAction::SetTrue)
                        .help("Submit to Slurm: one array task per shard into DATASET/shards/, then a merge into DATASET/merged"),
                )
                .arg(
                    Arg::new("shards")
                        .long("shards")
                        .value_name("N")
                        .value_parser(value_parser!(usize))
                        .default_value("10")
                        .help("With --slurm: array tasks (at most one per run)"),
                )
                .arg(
                    Arg::new("slurm-opt")
                        .long("slurm-opt")
                        .value_name("KEY=VALUE")
                        .action(ArgAction::Append)
                        .help("With --slurm: an #SBATCH --KEY=VALUE line (repeatable)"),
                )
                .arg(
                    Arg::new("dry-run")
                        .long("dry-run")
                        .action(ArgAction::SetTrue)
                        .help("With --slurm: print the scripts and commands, submit nothing"),
                )
                .arg(tree_arg())
                .arg(
                    Arg::new("plates")
                        .long("plates")
                        .value_name("FILE,...")
                        .required(true)
                        .help("Plate files (or folders of them), comma-separated"),
                )
                .arg(
                    Arg::new("seeds")
                        .long("seeds")
                        .value_name("FIRST-LAST")
                        .required(true)
                        .help("Seeds to record, e.g. 0-29"),
                )
                .arg(
                    Arg::new("dataset")
                        .long("dataset")
                        .value_name("DIR")
                        .required(true)
                        .help("The dataset folder (locked while recording)"),
                ),
        )))
        .subcommand(
            Command::new("inspect")
                .about("A run's trace: per-attempt timeline, per-node time and status counts")
                .arg(
                    Arg::new("run")
                        .value_name("RUN")
                        .required(true)
                        .help("trace.jsonl, or an eval job folder"),
                )
                .arg(Arg::new("record").long("record").value_name("FILE"))
                .arg(
                    Arg::new("export-chrome")
                        .long("export-chrome")
                        .value_name("FILE")
                        .help("Also write the trace as a Chrome trace"),
                ),
        )
        .subcommand(
            Command::new("completions")
                .about("Print a shell completion script: tines completions bash > /etc/bash_completion.d/tines")
                .arg(
                    Arg::new("shell")
                        .required(true)
                        .value_parser(value_parser!(clap_complete::Shell)),
                ),
        )
}

fn out_arg() -> Arg {
    Arg::new("out")
        .long("out")
        .short('o')
        .value_name("FILE")
        .help("Write to FILE instead of standard output")
}

fn eval_command() -> Command {
    let no_report = || {
        Arg::new("no-report")
            .long("no-report")
            .action(ArgAction::SetTrue)
            .help("Skip report.html")
    };
    let out = || Arg::new("out").long("out").value_name("DIR").required(true);
    session_args(run_args(
        Command::new("eval")
            .about("Every tree x plate x seed as its own session; results, records, traces per job; tables; report.html")
            .args_conflicts_with_subcommands(true)
            .subcommand_negates_reqs(true)
            .subcommand(
                Command::new("merge")
                    .about("Combine shard outputs (then tables and report)")
                    .arg(Arg::new("dirs").value_name("SHARD_DIR").num_args(1..).required(true))
                    .arg(out())
                    .arg(no_report()),
            )
            .subcommand(
                Command::new("report")
                    .about("Tables and report.html again from DIR's results")
                    .arg(Arg::new("dir").value_name("DIR").required(true)),
            )
            .subcommand(
                Command::new("status")
                    .about("A Slurm sweep's shards: done, running, failed or missing")
                    .arg(Arg::new("dir").value_name("DIR").required(true))
                    .arg(
                        Arg::new("resubmit")
                            .long("resubmit")
                            .action(ArgAction::SetTrue)
                            .help("Submit the failed and missing shards again (they resume), and a new merge after them"),
                    ),
            )
            .arg(
                Arg::new("trees")
                    .long("trees")
                    .value_name("A.yaml,B.yaml")
                    .required(true),
            )
            .arg(
                Arg::new("plates")
                    .long("plates")
                    .value_name("DIR|FILE,...")
                    .required(true),
            )
            .arg(
                Arg::new("anchor")
                    .long("anchor")
                    .value_name("FIELD=NAME")
                    .action(ArgAction::Append)
                    .help("Where the attempt timeline is read from: a node name (attempt, acquired, failed) or entry (target, p_vertical, p_angled, decision, force_window, stopped_by) or plugin event (probe_event); defaults: the shipped trees' names"),
            )
            .arg(
                Arg::new("seeds")
                    .long("seeds")
                    .value_name("N")
                    .value_parser(value_parser!(u64))
            .allow_negative_numbers(true)
                    .default_value("1"),
            )
            .arg(
                Arg::new("jobs")
                    .long("jobs")
                    .value_name("N")
                    .value_parser(value_parser!(usize))
            .allow_negative_numbers(true),
            )
            .arg(out())
            .arg(Arg::new("shard").long("shard").value_name("i/n"))
            .arg(
                Arg::new("max-jobs")
                    .long("max-jobs")
                    .value_name("N")
                    .value_parser(value_parser!(usize))
            .allow_negative_numbers(true),
            )
            .arg(Arg::new("resume").long("resume").action(ArgAction::SetTrue))
            .arg(Arg::new("bench").long("bench").action(ArgAction::SetTrue))
            .arg(
                Arg::new("trace-nodes")
                    .long("trace-nodes")
                    .action(ArgAction::SetTrue)
                    .help("Each job's trace.jsonl also gets a line per node tick (path, status, busy time), as `tines run --trace-json`; the run record has them either way"),
            )
            .arg(
                Arg::new("slurm")
                    .long("slurm")
                    .action(ArgAction::SetTrue)
                    .help("Submit the sweep to Slurm: one array task per shard into OUT/shards/, then a merge into OUT/merged"),
            )
            .arg(
                Arg::new("shards")
                    .long("shards")
                    .value_name("N")
                    .value_parser(value_parser!(usize))
                    .default_value("10")
                    .help("With --slurm: array tasks (at most one per job)"),
            )
            .arg(
                Arg::new("slurm-opt")
                    .long("slurm-opt")
                    .value_name("KEY=VALUE")
                    .action(ArgAction::Append)
                    .help("With --slurm: an #SBATCH --KEY=VALUE line, e.g. partition=cpu, time=02:00:00 (repeatable)"),
            )
            .arg(
                Arg::new("dry-run")
                    .long("dry-run")
                    .action(ArgAction::SetTrue)
                    .help("With --slurm: print the scripts and commands, submit nothing"),
            )
            .arg(no_report()),
    ))
}

/// What the command line said: clap's matches, and the `--NAME VALUE` flags it does not
/// know, which a config's `flags:` may declare.
pub struct Parsed {
    pub matches: ArgMatches,
    pub extra: Vec<(String, String)>,
}

/// Parses `argv` (without the program name). Unknown `--NAME[=VALUE]` flags of a
/// command that opens a session are set aside with their value (the next word, even if
/// it starts with `-`, so `--seed -1` reaches the config's check).
pub fn parse(argv: &[String]) -> Result<Parsed, clap::Error> {
    let mut cmd = cli();
    let sub = argv.iter().find(|a| !a.starts_with('-'));
    let known: Option<Vec<String>> = sub
        .and_then(|s| cmd.find_subcommand(s))
        .filter(|c| c.get_arguments().any(|a| a.get_id() == "set"))
        .map(|c| {
            // The command's own flags and those of its subcommands (`eval status --resubmit`).
            c.get_arguments()
                .chain(c.get_subcommands().flat_map(|s| s.get_arguments()))
                .filter_map(|a| a.get_long().map(str::to_string))
                .chain(["help".to_string()])
                .collect()
        });
    let mut kept = vec!["tines".to_string()];
    let mut extra = Vec::new();
    let mut it = argv.iter().peekable();
    let mut seen_sub = false;
    while let Some(a) = it.next() {
        if a == "--" {
            kept.push(a.clone());
            kept.extend(it.by_ref().cloned());
            break;
        }
        if !seen_sub {
            seen_sub = Some(a) == sub;
            kept.push(a.clone());
            continue;
        }
        let Some(known) = &known else {
            kept.push(a.clone());
            continue;
        };
        let Some(flag) = a.strip_prefix("--") else {
            kept.push(a.clone());
            continue;
        };
        let (name, inline) = match flag.split_once('=') {
            Some((n, v)) => (n, Some(v.to_string())),
            None => (flag, None),
        };
        if name.is_empty() || known.iter().any(|k| k == name) {
            kept.push(a.clone());
            continue;
        }
        let value = match inline {
            Some(v) => v,
            None => match it.next() {
                Some(v) => v.clone(),
                None => {
                    return Err(cmd.error(
                        clap::error::ErrorKind::InvalidValue,
                        format!("--{name} needs a value (flags beyond the command's own come from the --config file's `flags:`)"),
                    ))
                }
            },
        };
        extra.push((name.to_string(), value));
    }
    let matches = cmd.try_get_matches_from_mut(kept)?;
    Ok(Parsed { matches, extra })
}

/// The `--NAME` flags a subcommand knows (for suggestions).
pub fn known_flags(sub: &str) -> Vec<String> {
    cli()
        .find_subcommand(sub)
        .map(|c| {
            c.get_arguments()
                .filter_map(|a| a.get_long().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}
