//! The command lines refuse what they cannot use, naming the option.

use policy_host::cli::compare::CompareCli;
use policy_host::cli::eval::EvalCli;
use policy_host::cli::host::HostCli;
use policy_host::cli::train::TrainCli;

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// `base` followed by `extra`, as a command line.
/// The estimator configuration `proprio-eval --task t` with `flags` runs with.
fn eval_estimator(flags: &[&str]) -> estimator::EstimatorConfig {
    let all = [&["--task", "t"][..], flags].concat();
    EvalCli::parse(&args(&all)).unwrap().plan.estimator_config()
}

fn args_then(base: &[&str], extra: &[&str]) -> Vec<String> {
    args(&[base, extra].concat())
}

#[test]
fn the_host_needs_a_task_and_a_policy_and_a_sane_period() {
    let ok = HostCli::parse(&args(&[
        "--task",
        "t.toml",
        "--policy",
        "p.onnx",
        "--period-s",
        "0.25",
    ]))
    .unwrap();
    assert_eq!(ok.period_ns, 250_000_000);
    assert_eq!(ok.max_choices, None);
    let missing = HostCli::parse(&args(&["--task", "t.toml"])).err().unwrap();
    assert!(missing.starts_with("--policy is required"), "{missing}");
    for bad in ["0", "-1", "nan", "fast"] {
        let e = HostCli::parse(&args(&["--task", "t", "--policy", "p", "--period-s", bad]))
            .err()
            .unwrap();
        assert!(e.starts_with("--period-s"), "{bad}: {e}");
    }
    let unknown = HostCli::parse(&args(&["--task", "t", "--polcy", "p"]))
        .err()
        .unwrap();
    assert!(unknown.starts_with("unknown option --polcy"), "{unknown}");
    let dangling = HostCli::parse(&args(&["--task"])).err().unwrap();
    assert!(dangling.starts_with("--task needs a value"), "{dangling}");
}

#[test]
fn training_options_are_checked() {
    let base = ["--task", "t.toml", "--out", "o"];
    let plan = TrainCli::parse(&args(&base)).unwrap().plan;
    assert_eq!(plan.dqn.gamma, 0.98);
    assert_eq!(plan.dqn.adam.learning_rate, 1e-4);
    assert_eq!(plan.dqn.adam.l2, 0.01);
    for (flag, value) in [
        ("--epsilon", "1.5"),
        ("--observability", "mle"),
        ("--particles", "1"),
        ("--random-episodes", "many"),
    ] {
        let mut list = base.to_vec();
        list.extend([flag, value]);
        let e = TrainCli::parse(&args(&list)).err().unwrap();
        assert!(
            e.contains(flag.trim_start_matches('-').split('-').next().unwrap()),
            "{e}"
        );
    }
}

#[test]
fn an_evaluation_needs_something_to_evaluate() {
    let e = EvalCli::parse(&args(&["--task", "t", "--no-random", "true"]))
        .err()
        .unwrap();
    assert!(e.starts_with("nothing to evaluate"), "{e}");
    let cli = EvalCli::parse(&args(&["--task", "t", "--policy", "p.onnx"])).unwrap();
    assert_eq!(cli.methods.len(), 2);
    assert_eq!((cli.plan.episodes, cli.plan.particles), (100, 300));
    let e = EvalCli::parse(&args(&["--task", "t", "--encoder-sigma-scale", "0"]))
        .err()
        .unwrap();
    assert!(e.contains("--encoder-sigma-scale"), "{e}");
    assert_eq!(cli.plan.measurement_sigma_deg, None);
    let exact = EvalCli::parse(&args(&["--task", "t", "--measurement-sigma-deg", "0.01"])).unwrap();
    assert_eq!(exact.plan.measurement_sigma_deg, Some(0.01));
    for bad in ["-1", "nan", "inf", "tiny"] {
        let e = EvalCli::parse(&args(&["--task", "t", "--measurement-sigma-deg", bad]))
            .err()
            .unwrap();
        assert!(e.starts_with("--measurement-sigma-deg"), "{bad}: {e}");
    }
}

#[test]
fn a_model_error_in_the_simulated_truth_is_a_positive_scale() {
    let nominal = EvalCli::parse(&args(&["--task", "t"])).unwrap();
    assert!(nominal.plan.truth.is_nominal());
    let rough = EvalCli::parse(&args(&[
        "--task",
        "t",
        "--truth-friction-scale",
        "1.5",
        "--truth-mass-scale",
        "0.5",
    ]))
    .unwrap();
    assert_eq!(rough.plan.truth.friction_scale, 1.5);
    assert_eq!(rough.plan.truth.object_mass_scale, 0.5);
    for flag in ["--truth-friction-scale", "--truth-mass-scale"] {
        for bad in ["0", "-2", "nan", "inf", "rough"] {
            let e = EvalCli::parse(&args(&["--task", "t", flag, bad]))
                .err()
                .unwrap();
            assert!(e.starts_with(flag), "{flag} {bad}: {e}");
        }
    }
}

#[test]
fn a_particle_trace_turns_the_particles_recording_on() {
    let plain = EvalCli::parse(&args(&["--task", "t", "--trace", "d.csv"])).unwrap();
    assert!(!plain.plan.trace_particles && plain.particle_trace.is_none());
    let traced = EvalCli::parse(&args(&["--task", "t", "--particle-trace", "p.csv"])).unwrap();
    assert!(traced.plan.trace_particles);
    assert_eq!(
        traced.particle_trace.unwrap(),
        std::path::PathBuf::from("p.csv")
    );
}

#[test]
fn a_script_alone_is_something_to_evaluate_and_a_bad_one_is_named() {
    let only = ["--task", "t", "--no-random", "true", "--script"];
    let cli = EvalCli::parse(&args(&[&only[..], &["probe +y edge:5,insert:16"]].concat())).unwrap();
    assert_eq!(cli.methods.len(), 1);
    assert_eq!(cli.methods[0].label(), "scripted sequence");
    for bad in ["insert", "insert:0", ",", "probe +y edge:5,insert:-3"] {
        let e = EvalCli::parse(&args(&[&only[..], &[bad]].concat()))
            .err()
            .unwrap();
        assert!(e.starts_with("--script: "), "{bad}: {e}");
    }
}

#[test]
fn a_handover_needs_the_policy_it_hands_over_from_and_at_least_one_decision_of_it() {
    use policy_host::episode::script::DEFAULT_HANDOVER_AFTER_DECISIONS;
    use policy_host::eval::Method;
    let script = ["--handover-script", "probe +x edge:5,insert:16"];
    let alone = eval(
        &[
            &script[..],
            &["--no-random", "true", "--no-proposed", "true"],
        ]
        .concat(),
    )
    .unwrap();
    assert_eq!(alone.methods.len(), 1);
    match &alone.methods[0] {
        Method::ProposedThenScript {
            after_decisions, ..
        } => assert_eq!(*after_decisions, DEFAULT_HANDOVER_AFTER_DECISIONS),
        other => panic!("{other:?}"),
    }
    let beside = eval(&[&script[..], &["--handover-after", "40"]].concat()).unwrap();
    let labels: Vec<&str> = beside.methods.iter().map(|m| m.label()).collect();
    assert_eq!(
        labels,
        ["proposed", "random controllers", "proposed then script"]
    );
    let no_policy = EvalCli::parse(&args_then(&["--task", "t"], &script))
        .err()
        .unwrap();
    assert!(no_policy.contains("needs --policy"), "{no_policy}");
    let e = eval(&["--handover-after", "40"]).err().unwrap();
    assert!(e.contains("needs --handover-script"), "{e}");
    let e = eval(&[&script[..], &["--handover-after", "0"]].concat())
        .err()
        .unwrap();
    assert!(e.contains("at least 1"), "{e}");
    let e = eval(&["--handover-script", "insert:0"]).err().unwrap();
    assert!(e.starts_with("--handover-script: "), "{e}");
    // The host takes the same two flags, and refuses what the evaluation refuses.
    let (text, after) = host(&[&script[..], &["--handover-after", "40"]].concat())
        .unwrap()
        .handover
        .expect("a handover");
    assert_eq!((text.to_string().as_str(), after), (script[1], 40));
    assert_eq!(host(&[]).unwrap().handover, None);
    for bad in [
        &["--handover-after", "40"][..],
        &[&script[..], &["--handover-after", "0"]].concat(),
        &["--handover-script", "insert:0"],
    ] {
        assert_eq!(host(bad).err(), eval(bad).err(), "{bad:?}");
    }
}

#[test]
fn a_training_script_needs_its_episode_count_and_the_count_its_script() {
    let base = ["--task", "t", "--out", "o"];
    let plan = TrainCli::parse(&args(&base)).unwrap().plan;
    assert!(plan.script.is_none(), "the paper's scheme by default");
    let both = [
        &base[..],
        &["--script", "insert:4", "--script-episodes", "30"],
    ]
    .concat();
    let (script, episodes) = TrainCli::parse(&args(&both)).unwrap().plan.script.unwrap();
    assert_eq!((script.to_string(), episodes), ("insert:4".to_string(), 30));
    for alone in [
        &["--script", "insert:4"][..],
        &["--script-episodes", "30"][..],
        &["--script", "insert:4", "--script-episodes", "0"][..],
    ] {
        let e = TrainCli::parse(&args(&[&base[..], alone].concat()))
            .err()
            .unwrap();
        assert!(e.contains("go together"), "{alone:?}: {e}");
    }
    let bad = [&base[..], &["--script", "insert", "--script-episodes", "3"]].concat();
    let e = TrainCli::parse(&args(&bad)).err().unwrap();
    assert!(e.starts_with("--script: "), "{e}");
}

#[test]
fn the_filter_substeps_default_to_the_estimators_and_refuse_zero() {
    let default = estimator::EstimatorConfig::default().solver_iterations;
    let eval = EvalCli::parse(&args(&["--task", "t"])).unwrap();
    assert_eq!(eval.plan.filter.substeps, None);
    let config = eval.plan.estimator_config();
    assert_eq!((config.particles, config.solver_iterations), (300, default));
    let exact = policy_host::eval::FilterOverrides {
        substeps: Some(4),
        ..Default::default()
    };
    assert_eq!(exact.config(300).solver_iterations, Some(4));
    let task_file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/peg-in-hole.toml");
    let task = model::Task::load(&task_file).unwrap();
    assert_eq!(task.physics.solver_iterations, 4);
    assert_eq!(
        eval.plan.filter_substeps_for(&task),
        default.unwrap_or(task.physics.solver_iterations)
    );
    let exact_eval = EvalCli::parse(&args(&["--task", "t", "--filter-substeps", "4"])).unwrap();
    assert_eq!(exact_eval.plan.filter_substeps_for(&task), 4);
    let train = TrainCli::parse(&args(&["--task", "t", "--out", "o"])).unwrap();
    assert_eq!(train.plan.runner.estimator.solver_iterations, default);
    let exact = TrainCli::parse(&args(&[
        "--task",
        "t",
        "--out",
        "o",
        "--filter-substeps",
        "4",
    ]))
    .unwrap();
    assert_eq!(exact.plan.runner.estimator.solver_iterations, Some(4));
    assert_eq!(exact.plan.runner.estimator.particles, 30);
    for bad in ["0", "-2", "four"] {
        let e = EvalCli::parse(&args(&["--task", "t", "--filter-substeps", bad]))
            .err()
            .unwrap();
        assert!(e.starts_with("--filter-substeps"), "{bad}: {e}");
    }
}

#[test]
fn the_roughening_defaults_to_the_estimators_and_refuses_what_is_not_a_bandwidth() {
    let default = estimator::EstimatorConfig::default().roughening;
    let eval = EvalCli::parse(&args(&["--task", "t"])).unwrap();
    assert_eq!(eval.plan.estimator_config().roughening, default);
    let eval = EvalCli::parse(&args(&["--task", "t", "--roughening", "0.05"])).unwrap();
    assert_eq!(eval.plan.estimator_config().roughening, 0.05);
    let off = EvalCli::parse(&args(&["--task", "t", "--roughening", "0"])).unwrap();
    assert_eq!(off.plan.estimator_config().roughening, 0.0);
    let train = TrainCli::parse(&args(&["--task", "t", "--out", "o", "--roughening", "0.3"]));
    assert_eq!(train.unwrap().plan.runner.estimator.roughening, 0.3);
    for bad in ["-0.1", "inf", "NaN", "wide"] {
        let e = EvalCli::parse(&args(&["--task", "t", "--roughening", bad]))
            .err()
            .unwrap();
        assert!(e.starts_with("--roughening"), "{bad}: {e}");
    }
}

#[test]
fn the_inconsistency_check_defaults_to_the_estimators_and_inf_turns_it_off() {
    let default = estimator::EstimatorConfig::default().inconsistency_rise_chi2;
    assert_eq!(eval_estimator(&[]).inconsistency_rise_chi2, default);
    let off = eval_estimator(&["--inconsistency-rise", "inf"]);
    assert_eq!(off.inconsistency_rise_chi2, f64::INFINITY);
    let train = ["--task", "t", "--out", "o", "--inconsistency-rise", "1.5"];
    let train = TrainCli::parse(&args(&train)).unwrap();
    assert_eq!(train.plan.runner.estimator.inconsistency_rise_chi2, 1.5);
    for bad in ["0", "-1", "NaN", "high"] {
        let e = EvalCli::parse(&args(&["--task", "t", "--inconsistency-rise", bad]))
            .err()
            .unwrap();
        assert!(e.starts_with("--inconsistency-rise"), "{bad}: {e}");
    }
}

#[test]
fn the_shrinkage_defaults_to_the_estimators_and_needs_a_bandwidth_of_at_most_one() {
    let default = estimator::EstimatorConfig::default().roughening_shrinks;
    let eval = EvalCli::parse(&args(&["--task", "t"])).unwrap();
    assert_eq!(eval.plan.estimator_config().roughening_shrinks, default);
    let shrinks = ["--task", "t", "--roughening-shrinks", "true"];
    let eval = EvalCli::parse(&args(&shrinks)).unwrap();
    assert!(eval.plan.estimator_config().roughening_shrinks);
    let train = TrainCli::parse(&args(&[&shrinks[..], &["--out", "o"]].concat())).unwrap();
    assert!(train.plan.runner.estimator.roughening_shrinks);
    let wide = [&shrinks[..], &["--roughening", "1.2"]].concat();
    let e = EvalCli::parse(&args(&wide)).err().unwrap();
    assert!(e.starts_with("--roughening"), "{e}");
    let e = EvalCli::parse(&args(&["--task", "t", "--roughening-shrinks", "yes"]))
        .err()
        .unwrap();
    assert!(e.starts_with("--roughening-shrinks"), "{e}");
}

#[test]
fn the_contact_wait_defaults_to_the_estimators_takes_inf_and_refuses_negatives() {
    let default = estimator::EstimatorConfig::default().roughening_contact_wait_s;
    assert_eq!(eval_estimator(&[]).roughening_contact_wait_s, default);
    let never = ["--task", "t", "--roughening-contact-wait", "inf"];
    let eval = eval_estimator(&never[2..]);
    assert_eq!(eval.roughening_contact_wait_s, f64::INFINITY);
    let train = TrainCli::parse(&args(&[&never[..], &["--out", "o"]].concat())).unwrap();
    assert_eq!(
        train.plan.runner.estimator.roughening_contact_wait_s,
        f64::INFINITY
    );
    for bad in ["-1", "NaN", "soon"] {
        let e = EvalCli::parse(&args(&["--task", "t", "--roughening-contact-wait", bad]))
            .err()
            .unwrap();
        assert!(e.starts_with("--roughening-contact-wait"), "{bad}: {e}");
    }
}

#[test]
fn the_estimators_own_ranges_are_refused_naming_the_flag() {
    for (flag, bad) in [
        ("--particles", "20000"),
        ("--filter-substeps", "65"),
        ("--roughening", "NaN"),
    ] {
        let e = EvalCli::parse(&args(&["--task", "t", flag, bad]))
            .err()
            .unwrap();
        assert!(e.starts_with(flag), "{flag} {bad}: {e}");
        let e = TrainCli::parse(&args(&["--task", "t", "--out", "o", flag, bad]))
            .err()
            .unwrap();
        assert!(e.starts_with(flag), "train {flag} {bad}: {e}");
    }
}

#[test]
fn the_exploration_hold_defaults_to_one_and_refuses_zero() {
    let train = |extra: &[&str]| TrainCli::parse(&args_then(&["--task", "t", "--out", "o"], extra));
    assert_eq!(train(&[]).unwrap().plan.exploration_hold, 1);
    let held = train(&["--exploration-hold", "8"]).unwrap();
    assert_eq!(held.plan.exploration_hold, 8);
    let e = train(&["--exploration-hold", "0"]).err().unwrap();
    assert!(e.contains("--exploration-hold"), "{e}");
    let e = train(&["--exploration-hold", "eight"]).err().unwrap();
    assert!(e.contains("--exploration-hold"), "{e}");
}

#[test]
fn the_lost_truth_penalty_is_off_by_default_and_refuses_what_is_not_a_cost() {
    let train = |extra: &[&str]| TrainCli::parse(&args_then(&["--task", "t", "--out", "o"], extra));
    let paper = train(&[]).unwrap().plan.costs;
    assert_eq!((paper.lost_penalty, paper.lost_sigma), (0.0, 3.0));
    let lost = train(&["--lost-penalty", "1.5", "--lost-sigma", "4"]).unwrap();
    assert_eq!(
        (lost.plan.costs.lost_penalty, lost.plan.costs.lost_sigma),
        (1.5, 4.0)
    );
    for bad in [
        ["--lost-penalty", "-1"],
        ["--lost-penalty", "inf"],
        ["--lost-sigma", "0"],
        ["--lost-sigma", "NaN"],
    ] {
        let e = train(&bad).err().unwrap();
        assert!(e.contains(bad[0]), "{bad:?}: {e}");
    }
}

#[test]
fn training_and_evaluation_scale_the_encoder_sigma_alike_and_refuse_what_is_not_a_factor() {
    let train = |extra: &[&str]| TrainCli::parse(&args_then(&["--task", "t", "--out", "o"], extra));
    assert_eq!(train(&[]).unwrap().encoder_sigma_scale, 1.0);
    let doubled = train(&["--encoder-sigma-scale", "2"]).unwrap();
    assert_eq!(doubled.encoder_sigma_scale, 2.0);
    assert_eq!(
        eval(&["--encoder-sigma-scale", "2"])
            .unwrap()
            .encoder_sigma_scale,
        2.0
    );
    for bad in ["0", "-1", "nan", "inf", "twice"] {
        let e = train(&["--encoder-sigma-scale", bad]).err().unwrap();
        assert!(e.starts_with("--encoder-sigma-scale: "), "{bad}: {e}");
        let e = eval(&["--encoder-sigma-scale", bad]).err().unwrap();
        assert!(e.starts_with("--encoder-sigma-scale: "), "{bad}: {e}");
    }
}

/// A task and a policy, then `extra`: what the evaluation and the host both need.
fn with_a_policy(extra: &[&str]) -> Vec<String> {
    args_then(&["--task", "t", "--policy", "p.onnx"], extra)
}

fn eval(extra: &[&str]) -> Result<EvalCli, String> {
    EvalCli::parse(&with_a_policy(extra))
}

fn host(extra: &[&str]) -> Result<HostCli, String> {
    HostCli::parse(&with_a_policy(extra))
}

/// The evaluation and the host both refuse each of `bad` for `flag`, with an error that
/// `names` the flag.
fn both_refuse(flag: &str, bad: &[&str], names: impl Fn(&str, &str) -> bool) {
    for value in bad {
        let args = [flag, value];
        let e = eval(&args).err().unwrap();
        assert!(names(&e, flag), "eval, {value}: {e}");
        let e = host(&args).err().unwrap();
        assert!(names(&e, flag), "host, {value}: {e}");
    }
}

#[test]
fn the_evaluation_and_the_host_hold_exploration_as_training_does() {
    assert_eq!(eval(&[]).unwrap().plan.exploration_hold, 1);
    assert_eq!(host(&[]).unwrap().exploration_hold, 1);
    let held = ["--exploration-hold", "5"];
    assert_eq!(eval(&held).unwrap().plan.exploration_hold, 5);
    assert_eq!(host(&held).unwrap().exploration_hold, 5);
    both_refuse("--exploration-hold", &["0", "-2", "five"], |e, flag| {
        e.contains(flag)
    });
}

#[test]
fn the_switch_margin_defaults_to_the_argmax_and_refuses_what_is_not_a_margin() {
    assert_eq!(eval(&[]).unwrap().plan.switch_margin, 0.0);
    assert_eq!(host(&[]).unwrap().switch_margin, 0.0);
    let margin = ["--switch-margin", "0.5"];
    assert_eq!(eval(&margin).unwrap().plan.switch_margin, 0.5);
    assert_eq!(host(&margin).unwrap().switch_margin, 0.5);
    both_refuse(
        "--switch-margin",
        &["-0.1", "nan", "inf", "half"],
        |e, flag| e.starts_with(flag),
    );
    // Training's greedy rounds take the same margin, checked the same way.
    let train = |extra: &[&str]| TrainCli::parse(&args_then(&["--task", "t", "--out", "o"], extra));
    assert_eq!(train(&[]).unwrap().plan.switch_margin, 0.0);
    assert_eq!(train(&margin).unwrap().plan.switch_margin, 0.5);
    let e = train(&["--switch-margin", "-0.1"]).err().unwrap();
    assert!(e.starts_with("--switch-margin"), "{e}");
}

#[test]
fn an_evaluation_split_at_first_episode_covers_the_whole_ones_seeds() {
    use policy_host::eval::{EvalPlan, TableContext, eval_seeds, markdown};
    let whole = eval_seeds(0, 100);
    let mut split = eval_seeds(0, 30);
    split.extend(eval_seeds(30, 70));
    assert_eq!(split, whole);
    let cli = EvalCli::parse(&args(&["--task", "t"])).unwrap();
    assert_eq!(cli.plan.first_episode, 0);
    let later = EvalCli::parse(&args(&[
        "--task",
        "t",
        "--first-episode",
        "30",
        "--episodes",
        "70",
    ]))
    .unwrap();
    let plan: EvalPlan = later.plan;
    assert_eq!(plan.first_episode, 30);
    let task_file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/peg-in-hole.toml");
    let task = model::Task::load(&task_file).unwrap();
    let context = TableContext {
        task_file: &task_file,
        task: &task,
        plan: &plan,
        condition: String::new(),
    };
    let table = markdown(&context, &[]);
    assert!(table.contains("on seeds 10000030..=10000099"), "{table}");
    let e = EvalCli::parse(&args(&["--task", "t", "--first-episode", "-1"]))
        .err()
        .unwrap();
    assert!(e.contains("--first-episode"), "{e}");
}

#[test]
fn a_comparison_needs_both_traces_and_takes_a_method_for_each() {
    let ok = CompareCli::parse(&args(&[
        "--baseline",
        "a.csv",
        "--candidate",
        "b.csv",
        "--candidate-method",
        "DQN+MLE",
    ]))
    .unwrap();
    assert_eq!(ok.baseline_method, None);
    assert_eq!(ok.candidate_method.as_deref(), Some("DQN+MLE"));
    let missing = CompareCli::parse(&args(&["--baseline", "a.csv"]))
        .err()
        .unwrap();
    assert!(missing.starts_with("--candidate is required"), "{missing}");
    let unknown = CompareCli::parse(&args(&["--seed", "1"])).err().unwrap();
    assert!(unknown.starts_with("unknown option --seed"), "{unknown}");
}
