# Print an optspec for argparse to handle cmd's options that are independent of any subcommand.
function __fish_pam_global_optspecs
    string join \n q/quiet h/help V/version
end

function __fish_pam_needs_command
    # Figure out if the current invocation already has a command.
    set -l cmd (commandline -opc)
    set -e cmd[1]
    argparse -s (__fish_pam_global_optspecs) -- $cmd 2>/dev/null
    or return
    if set -q argv[1]
        # Also print the command, so this can be used to figure out what it is.
        echo $argv[1]
        return 1
    end
    return 0
end

function __fish_pam_using_subcommand
    set -l cmd (__fish_pam_needs_command)
    test -z "$cmd"
    and return 1
    contains -- $cmd[1] $argv
end

complete -c pam -n "__fish_pam_needs_command" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_needs_command" -s h -l help -d 'Print help'
complete -c pam -n "__fish_pam_needs_command" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_needs_command" -f -a "record" -d 'Record a time series from the simulated arm'
complete -c pam -n "__fish_pam_needs_command" -f -a "filter" -d 'Zero-phase low-pass filter columns of a time series, optionally adding derivatives'
complete -c pam -n "__fish_pam_needs_command" -f -a "subsample" -d 'Select N rows of a time series as a training set'
complete -c pam -n "__fish_pam_needs_command" -f -a "plant" -d 'Print the plant\'s effects: what each does, whether it is on, its parameters'
complete -c pam -n "__fish_pam_needs_command" -f -a "convert" -d 'Convert a time series between Parquet, MCAP and CSV'
complete -c pam -n "__fish_pam_needs_command" -f -a "fit-gp" -d 'Fit GP forward-dynamics models (thesis ch. 3) on a recording'
complete -c pam -n "__fish_pam_needs_command" -f -a "eval-nrmse" -d 'Evaluate a model file on a (held-out) recording: NRMSE per joint'
complete -c pam -n "__fish_pam_needs_command" -f -a "calibrate" -d 'Calibrate a physics model to measured data'
complete -c pam -n "__fish_pam_needs_command" -f -a "diagnose" -d 'Diagnose a model on held-out data: where it fails and which physical effect is missing'
complete -c pam -n "__fish_pam_needs_command" -f -a "tune-bo" -d 'Tune the PID + feedforward + co-contraction gains of each joint by Bayesian optimisation (thesis Algorithm 1)'
complete -c pam -n "__fish_pam_needs_command" -f -a "pareto" -d 'The non-dominated trials of a tune-bo log (Eq. 2.19), per joint'
complete -c pam -n "__fish_pam_needs_command" -f -a "track-vrc" -d 'Track a reference with variance-regularised control (VRC) and a GP forward model'
complete -c pam -n "__fish_pam_needs_command" -f -a "replay-balls" -d 'Replay recorded table-tennis ball flights: their spread (Fig. 4.2), drag and launcher'
complete -c pam -n "__fish_pam_needs_command" -f -a "train-ppo" -d 'Learn to return (or smash) table-tennis balls with PPO on the simulated arm'
complete -c pam -n "__fish_pam_needs_command" -f -a "eval-policy" -d 'Evaluate PPO policies on the table-tennis task: hit and return rates, landings, speeds'
complete -c pam -n "__fish_pam_needs_command" -f -a "sweep" -d 'Run one shard of a sweep: the jobs of LIST that are this shard\'s, each as CMD with the job\'s line appended (split at white space, no quoting), and write their output as a part'
complete -c pam -n "__fish_pam_needs_command" -f -a "merge" -d 'Merge the parts that `pam sweep` wrote for the shards of one sweep: the header and every job\'s rows in the list\'s order, exactly the bytes of the unsharded run (`--shard 1/1`)'
complete -c pam -n "__fish_pam_needs_command" -f -a "check" -d 'Check recordings against the time-series contract and the readers\' plausibility rules'
complete -c pam -n "__fish_pam_needs_command" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c pam -n "__fish_pam_using_subcommand record" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand record" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand record" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand record" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand record" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand record" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand record" -l excite -d 'What drives the arm (see above)' -r -f -a "slow\t''
fast\t''
mixed\t''
steps\t''
chirp\t''
random\t''
ballistic\t''
sweep\t''
pid:sine0.05\t''
pid:sine0.1\t''
pid:triangle\t''
pid:triangle-fast\t''
pid:hit\t''"
complete -c pam -n "__fish_pam_using_subcommand record" -l duration -d 'Length of the recording in seconds (default 60, or the reference\'s own length)' -r
complete -c pam -n "__fish_pam_using_subcommand record" -l gains -d 'PID gains for pid:REF (TOML: joint_0 = [kP, kD, kI, kpos, kvel, kacc, p0], ...; joints not named keep the hand-tuned gains)' -r -F
complete -c pam -n "__fish_pam_using_subcommand record" -l dither -d 'With pid:REF: exploration added to the PID\'s commands, the standard deviation in bar of a random offset per joint, held 50-300 ms, added to one muscle of the pair and taken from the other. Data for a model that will choose commands (`pam track-vrc`) need it: without it a PID\'s command is nearly a function of what it measured' -r
complete -c pam -n "__fish_pam_using_subcommand record" -l seed -d 'Seed of every random choice (excitation, sensor noise): same seed, same bytes' -r
complete -c pam -n "__fish_pam_using_subcommand record" -s o -l output -d 'Output file; `-` or omitted writes stdout (csv unless --format says otherwise)' -r -F
complete -c pam -n "__fish_pam_using_subcommand record" -l format -d 'Output format (default: from the output\'s extension, csv on stdout)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand record" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand record" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand record" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand filter" -s o -l output -d 'Output file; `-` or omitted writes stdout (csv unless --format says otherwise)' -r -F
complete -c pam -n "__fish_pam_using_subcommand filter" -l format -d 'Output format (default: from the output\'s extension, csv on stdout)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand filter" -l input-format -d 'Input format (default: from the input\'s extension, else sniffed from its content)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand filter" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l columns -d 'Columns to filter (comma-separated; `*` stands for a number: q_*, p_des_*, dq_*_f)' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l order -d 'Butterworth order (1-20; the thesis filters targets with order 10)' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l cutoff -d 'Cut-off frequency in Hz (below half the sampling rate)' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l suffix -d 'Keep the raw columns and add the filtered ones with this suffix' -r
complete -c pam -n "__fish_pam_using_subcommand filter" -l derivatives -d 'Add d<column> derivative columns of the (filtered) columns'
complete -c pam -n "__fish_pam_using_subcommand filter" -l derivatives-only -d 'Do not filter: only add d<column> derivatives of the raw columns (the noisy finite differences of the thesis\'s s^noisy state, Eq. 3.12)'
complete -c pam -n "__fish_pam_using_subcommand filter" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand filter" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand filter" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand subsample" -s o -l output -d 'Output file; `-` or omitted writes stdout (csv unless --format says otherwise)' -r -F
complete -c pam -n "__fish_pam_using_subcommand subsample" -l format -d 'Output format (default: from the output\'s extension, csv on stdout)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand subsample" -l input-format -d 'Input format (default: from the input\'s extension, else sniffed from its content)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand subsample" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -l method -d 'Selection method' -r -f -a "random\t''
equidistant\t''
kmeans\t''"
complete -c pam -n "__fish_pam_using_subcommand subsample" -s n -l count -d 'Number of rows to keep' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -l columns -d 'Columns that span the space k-means clusters in (`*` stands for a number: q_*, dq_*_f); every method checks that they name columns' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -l seed -d 'Seed of random and k-means selection' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -l max-iter -d 'Largest number of Lloyd iterations of k-means' -r
complete -c pam -n "__fish_pam_using_subcommand subsample" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand subsample" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand subsample" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand plant" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand plant" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand plant" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand plant" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand plant" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand plant" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand plant" -l format -d 'The listing\'s format' -r -f -a "text\t'For people: every effect with its parameters, units and sources'
toml\t'A complete plant file, every field'
json\t'The same for scripts'"
complete -c pam -n "__fish_pam_using_subcommand plant" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand plant" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand plant" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand convert" -s o -l output -d 'Output file; `-` or omitted writes stdout (csv unless --format says otherwise)' -r -F
complete -c pam -n "__fish_pam_using_subcommand convert" -l format -d 'Output format (default: from the output\'s extension, csv on stdout)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand convert" -l input-format -d 'Input format (default: from the input\'s extension, else sniffed from its content)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand convert" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand convert" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand convert" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand convert" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand convert" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand convert" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -s o -l output -d 'Model file to write (JSON); `-` or omitted writes stdout' -r -F
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l features -d 'State composition: s1..s5 or a spec like \'q[t..t-2], p[t], p_des[t-1]\'' -r -f -a "s1\t''
s2\t''
s3\t''
s4\t''
s5\t''"
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l kernel -d 'Covariance function: se (squared exponential ARD, Eq. 3.8) or matern52 (Eq. 2.11)' -r -f -a "se\t''
matern52\t''"
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l select -d 'Training-point selection: kmeans, random, equidistant, or all usable rows' -r -f -a "kmeans\t''
random\t''
equidistant\t''
all\t''"
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -s n -l points -d 'Number of training points per joint' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l restarts -d 'Optimiser restarts beyond the first start (drawn where the likelihood is informative: lengthscales near each input\'s spread, variances near the standardised targets\')' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l seed -d 'Seed of the selection and the restarts' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l target-suffix -d 'Learn the change of q_j<SUFFIX> (e.g. _f after pam filter --suffix _f) instead of q_j' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l joints -d 'Joints to model' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l input-format -d 'Input format (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand fit-gp" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -s m -l model -d 'Model file from pam fit-gp' -r -F
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l against -d 'Compare with the raw angles or with the filtered ones (q_j<suffix>)' -r -f -a "raw\t'The measured angles q_j'
filtered\t'The filtered angles q_j<suffix>'"
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l suffix -d 'Suffix of the filtered angle columns' -r
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l threshold -d 'Free-run error (rad) that ends the prediction horizon' -r
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l format -d 'Table format: md (Markdown), csv or json' -r -f -a "md\t'A Markdown table'
csv\t''
json\t''"
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -s o -l output -d 'Write the table here instead of stdout' -r -F
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l input-format -d 'Input format (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -l free-run -d 'Also evaluate a free-run rollout'
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand eval-nrmse" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l model -d 'Start from this physics model file (its effects and calibrated values); --with adds effects to it' -r -F
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l free -d 'Free parameters instead of the defaults: EFFECT.PARAM, EFFECT.PARAM[i], EFFECT.scale or arm.PARAM[i] (a per-joint parameter without index frees all of its elements)' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l fix -d 'Parameters to hold at their values (removed from the free set)' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l horizon -d 'Rows between re-anchoring to the measurement (1 = one-step error)' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l cutoff -d 'Low-pass cut-off (Hz) of the angles the anchoring velocities come from' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l max-iter -d 'Levenberg-Marquardt iterations at most, per stage (half of them in the pneumatic and mechanical stages). A stage also ends when its cost fell by less than 0.1 % over five iterations' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l starts -d 'Starting points: the given values, and each further one with every free parameter (but the refinements) times its own factor in [0.7, 1.3], drawn with --seed. Every start runs the pneumatic and mechanical stages; the one that then predicts the recording best at the horizon runs the last stages, as does the given start, and the better end is kept, so more starts never fit worse than one (with --one-stage, every start is fitted whole and the best end kept). The model file lists every start (`fit.starts`). A fit can stop in a minimum far from the best (an inertia at its bound, force-velocity doing the damping\'s work); 1 fits once. The starts run side by side (as many at once as there are cores, at least three), each fitting as it would alone, so they fill the cores one fit leaves idle' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l seed -d 'Seed of the further starts\' draw' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l prior-std -d 'The prior\'s standard deviation, relative to each parameter\'s starting value' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l format -d 'Report on stderr as text (default) or json on stdout' -r -f -a "text\t''
json\t''"
complete -c pam -n "__fish_pam_using_subcommand calibrate" -s o -l output -d 'Model file to write (JSON); `-` or omitted writes stdout' -r -F
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l input-format -d 'Input format (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l no-robust -d 'Plain least squares instead of Huber-weighted'
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l one-stage -d 'Fit every free parameter at once on the angle error, without the pneumatic and mechanical stages'
complete -c pam -n "__fish_pam_using_subcommand calibrate" -l no-prior -d 'No prior: plain (robust) least squares'
complete -c pam -n "__fish_pam_using_subcommand calibrate" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand calibrate" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand calibrate" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand diagnose" -s m -l model -d 'Model file (pam calibrate or pam fit-gp)' -r -F
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l horizon -d 'Rows between re-anchoring for the horizon error (default: the model\'s)' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l format -d 'Report format: text or json (in json each effect carries its `remedy`: what adds it, structured, and `command`: the command line that carries it out)' -r -f -a "text\t''
json\t''"
complete -c pam -n "__fish_pam_using_subcommand diagnose" -s o -l output -d 'Write the report here instead of stdout' -r -F
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l plot -d 'Also write a plot: the ranked missing effects, measured against predicted per joint with worst windows shaded, the prediction error under each joint (and the ladder\'s error after each step); SVG, or PNG for a name ending in .png' -r -F
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l train -d 'Training recording for the refits and the ladder (default: the recording the model was calibrated or fitted on, if it is still there)' -r -F
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l max-steps -d 'Effects the ladder adds at most (a removal follows the addition it answers)' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l save-model -d 'Write the ladder\'s final model here' -r -F
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l permutations -d 'Shifts of the null distribution per effect' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l alpha -d 'Significance level, in (0, 1) [default: 0.05 for a physics model\'s refit check, 0.01 for the screen]' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l min-gain -d 'Physics models: the smallest relative fall of the validation error worth adding an effect for; a candidate is significant when the Holm-corrected p-value of "it lowers the error by more than this" is at most --alpha' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l min-score -d 'GP models: smallest held-out fraction of residual variance an effect\'s signature must explain to be flagged' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l seed -d 'Seed of the null distributions' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l input-format -d 'Input format (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l ladder -d 'Add significant effects one at a time, refitting on the training recording'
complete -c pam -n "__fish_pam_using_subcommand diagnose" -l no-refit -d 'The screen alone (fast): candidates ordered by their signatures, none decided'
complete -c pam -n "__fish_pam_using_subcommand diagnose" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand diagnose" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand diagnose" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -s o -l output -d 'The trial log to write (Parquet)' -r -F
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l reference -d 'Reference to track: a name (the possible values) or a file with t and q_ref_0..q_ref_3' -r -f -a "sine0.05\t''
sine0.1\t''
triangle\t''
triangle-fast\t''
hit\t''"
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l duration -d 'Seconds tracked per trial (default: the reference\'s own duration, else 10)' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l joints -d 'Joints to tune, in order' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l trials -d 'Trials per joint' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l initial -d 'Random trials before BO takes over, per joint' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l bounds -d 'Parameter bounds (TOML: kp = [0.0, 4.0], ...; unnamed ones keep their defaults)' -r -F
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l weights -d 'Weights of the position, velocity and action losses (Eq. 2.18)' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l gains -d 'Gains of the joints not yet tuned (TOML as for pam record --gains; default: hand-tuned)' -r -F
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l seed -d 'Seed of the optimisers and of the plant\'s sensor noise' -r
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l gains-out -d 'Write the tuned gains here (TOML for pam record --gains)' -r -F
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l plot -d 'Plot the best loss so far against the trial, per joint (Fig. 2.12); SVG, or PNG for a .png name' -r -F
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -l resume -d 'Continue from the trials already in --output (made with the same settings)'
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand tune-bo" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand pareto" -l objectives -d 'Loss columns to minimise together (at least two)' -r
complete -c pam -n "__fish_pam_using_subcommand pareto" -l format -d 'The report\'s format' -r -f -a "text\t'A table per joint'
csv\t'The fronts\' rows'
json\t''"
complete -c pam -n "__fish_pam_using_subcommand pareto" -s o -l output -d 'Write the report here instead of stdout' -r -F
complete -c pam -n "__fish_pam_using_subcommand pareto" -l plot -d 'Also write the scatter plot (SVG, or PNG for a .png name)' -r -F
complete -c pam -n "__fish_pam_using_subcommand pareto" -l input-format -d 'Input format (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand pareto" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand pareto" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand pareto" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l model -d 'GP dynamics model of all four joints (`pam fit-gp`; its inputs must be the arm\'s q, dq, p, dp and p_des at any lags)' -r -F
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l reference -d 'Reference: a name or a file with t and q_ref_0..q_ref_3 (rad)' -r -f -a "sine0.05\t''
sine0.1\t''
triangle\t''
triangle-fast\t''
hit\t''"
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l q-weights -d 'Diagonal of Q (Eq. 3.16), one weight per joint' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l horizon -d 'Steps ahead the cost looks. 1 is the thesis\'s one-step control. With H > 1 the pressures are held for H steps and the model is rolled out, the muscle pressures following the command by a first-order lag estimated online; the cost sums Eq. 3.19 over t+1..t+H (beyond the thesis, its "multi-step" future work)' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l max-iter -d 'Solver iterations per joint and control step' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l duration -d 'Seconds of control (default: the reference\'s own length, or 30)' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l seed -d 'Seed of the plant\'s noise: same seed, same bytes' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -s o -l output -d 'Output file; `-` or omitted writes stdout (csv unless --format says otherwise)' -r -F
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l format -d 'Output format (default: from the output\'s extension, csv on stdout)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l plot -d 'Plot (.svg or .png): per joint the reference, this run and every --compare run, and their errors against the +-1 deg band (Fig. 3.4), with a table of RMSE and time within the band' -r -F
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l compare -d 'Another tracking run to draw beside this one (any table with t, q_0..q_3 and q_ref_0..q_ref_3: `pam record --excite pid:REF`, another `pam track-vrc`), as LABEL=FILE; repeatable. Needs --plot' -r
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -l no-variance -d 'Drop the variance term tr(Q Sigma): minimise Eq. 3.17 alone (the ablation)'
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand track-vrc" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l hitting-plane -d 'y of the robot\'s hitting plane (m, table frame; default: the arm\'s base, 0.1175)' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l launch-plane -d 'y of the launch plane, where the launch states are taken (m; default: the median of the flights\' third samples, about 10 cm in front of the launcher)' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l drag-coefficient -d 'The drag coefficient of the simulated balls (the ITTF ball: 40 mm, 2.7 g). The default was fitted to the 20 shipped flights (0.384 +- 0.007)' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l simulate -d 'Draw N flights from the launcher model fitted to the flights read' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l seed -d 'Seed of the launches, of the test\'s permutations and of the arm\'s sensor noise in --episodes: same seed, same bytes' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l permutations -d 'Permutations of the two-sample test' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l report-format -d 'The report\'s format (on stdout)' -r -f -a "text\t''
json\t''"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -s o -l output -d 'Write the flights as a ball table (.parquet, .mcap, .csv): the simulated ones with --simulate, else the recorded ones as read' -r -F
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l format -d 'The format of -o and --episodes (default: from the extension)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l plot -d 'Figure (.svg or .png): top and side views of the flights with the table, the bounces and the crossings of the hitting plane; the mean and spread against time' -r -F
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l input-format -d 'Input format of ball tables (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l episodes -d 'Replay each flight (the simulated ones with --simulate) in the episode of the thesis\'s Algorithm 2 against the simulated arm at rest (its desired pressures held) and write the episodes as one time series (.parquet, .mcap, .csv): the contract\'s columns, the ball\'s and the racket\'s (`/pam/ball` and `/pam/racket` in MCAP, for Foxglove), hit, reward, episode' -r -F
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l episode-plot -d 'With --episodes: top and side views of the ball\'s and the racket\'s paths of the first 10 episodes (.svg or .png)' -r -F
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l task -d 'With --episodes: the task whose reward the episodes get (Eqs. 4.3 and 4.4)' -r -f -a "return\t'Return the ball to b_des (Eq. 4.4)'
smash\t'Return it there fast: Eq. 4.4 times the ball\'s largest speed after the hit'"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -l fit-drag -d 'Fit the drag to each flight (by Levenberg-Marquardt on its positions before the first bounce); the simulated balls fly with drags and bounce with restitutions drawn with their launches'
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand replay-balls" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l balls -d 'The ball set: folders of JSON flights, JSON flights or ball tables' -r -F
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l task -d 'The task of thesis 4.3' -r -f -a "return\t'Return the ball to b_des (Eq. 4.4)'
smash\t'Return it there fast: Eq. 4.4 times the ball\'s largest speed after the hit'"
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l steps -d 'Environment steps of 10 ms to learn for (rounded up to whole updates)' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l seed -d 'Seed of the initial weights, the balls drawn, the actions and the arm\'s noise: same seed, same bytes (whatever --threads)' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -s o -l output -d 'The policy file (and checkpoint)' -r -F
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l log -d 'The learning log, one row per update (.parquet, .mcap, .csv)' -r -F
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l plot -d 'The learning curve (Fig. 4.3): the episodes\' reward and the hit rate against the steps (.svg or .png)' -r -F
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l checkpoint-every -d 'Write the policy file every U updates' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l action-scale -d 'Bar per unit of action: the policy\'s action times S is the change of a desired pressure (then clipped to 0.3 bar). 1 is the thesis\'s action in bar; 0.3 makes the clip the unit, so the first policy\'s noise (a standard deviation of 1) is the largest step rather than three times it. Kept in the policy file for `pam eval-policy`' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l max-updates -d 'Stop after U updates of this invocation, with a checkpoint (for batch jobs with a time limit: `--resume` goes on)' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l threads -d 'Threads: with 2 or more the policy\'s and the value\'s network learn side by side (so 2 is all it uses); the bytes are those of 1' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l ppo-defaults -d 'The defaults of the flags below: table-4.1 (the values shown) or sb3 (2 x 64 units, 2048 steps, 32 minibatches, 10 epochs, clip 0.2 without the value\'s, vf-coef 1, ent-coef 0, gamma 0.99, lam 0.95, a constant lr 3e-4, max-grad-norm 0.5, no observation normalisation, time limits bootstrapped)' -r -f -a "table-4.1\t'The thesis\'s Table 4.1 (ppo2)'
sb3\t'stable-baselines3 2.9\'s PPO defaults, in ppo2\'s terms (`pam::rl::train::PpoConfig::sb3`)'"
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l hidden -d 'Hidden layers of each network [default: 512]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l nsteps -d 'Steps per update [default: 4096]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l nminibatches -d '[default: 8]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l noptepochs -d '[default: 32]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l cliprange -d 'Clip range of the ratio and of the value [default: 0.4]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l vf-coef -d 'The value loss\'s weight; ppo2\'s value loss is half the mean squared error [default: 0.66023]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l ent-coef -d '[default: 0.001]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l gamma -d '[default: 0.9999]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l lam -d '[default: 0.98438]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l lr -d 'Adam\'s learning rate at the start; it falls linearly to 0 [default: 1e-3]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l max-grad-norm -d 'The largest global norm of a gradient step [default: 0.05]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l adam-eps -d '[default: 1e-5]' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l pendulum -d 'Learn gymnasium\'s Pendulum-v1 instead (its dynamics in Rust): the learner checked against stable-baselines3 on a task both know (`scripts/ppo-vs-sb3.sh`)'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l resume -d 'Go on from the policy file of -o (its settings, ball set and arm must be this command\'s)'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l hold-after-hit -d 'After the racket touched the ball, the arm holds its pressures to the episode\'s end in one step of the agent (the steps that change neither the ball nor the reward are not the agent\'s, as in the group\'s later code). By default the policy acts to the end'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l no-clip-value -d 'Do not clip the value (stable-baselines3\'s default)'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l constant-lr -d 'Keep the learning rate constant'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -l no-normalize-obs -d 'Do not normalise the observations'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand train-ppo" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l balls -d 'The ball set: folders of JSON flights, JSON flights or ball tables' -r -F
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l episodes -d 'Episodes per policy (default: one per flight of the set)' -r
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l seed -d 'Seed of the arm\'s noise and of the sampled actions: same seed, same bytes' -r
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l report-format -d 'The report\'s format (on stdout)' -r -f -a "text\t''
json\t''"
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l plot -d 'Figure (.svg or .png): the landing points against b_des (Fig. 4.7) and histograms of the ball\'s largest speed after the hit (Fig. 4.6), one colour per policy' -r -F
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -s o -l output -d 'Write the episodes as one time series (.parquet, .mcap, .csv)' -r -F
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l format -d 'The format of -o (default: from the extension)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l plant -d 'Plant file (TOML; see `pam plant --format toml` for every field)' -r -F
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l preset -d 'Built-in plant (without --plant or --preset: realistic)' -r -f -a "ideal\t'No unobserved effect'
realistic\t'Every effect of the arm'"
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l with -d 'Switch effects on (comma-separated names, after the file or preset); `EFFECT=S` also sets its strength `scale` to S (`hysteresis=2`: twice the default)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l without -d 'Switch effects off (comma-separated names)' -r -f -a "delay\t''
pressure_lag\t''
air\t''
mckibben\t''
force_velocity\t''
hysteresis\t''
slack\t''
viscous\t''
drag\t''
friction\t''
gravity\t''
two_link\t''
thermal\t''
crosstalk\t''
encoder_delay\t''
quantization\t''
pressure_noise\t''"
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l perturb-arm -d 'Another robot of the same design: multiply each arm parameter a lab cannot read off a datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit, the force law\'s epsilon and rubber stiffness, force-velocity, damping, gravity: what `pam calibrate` learns by default, but the force law\'s refinements, which stay at their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %' -r
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l arm-seed -d 'Seed of the --perturb-arm draw (one robot per seed)' -r
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -l sampled -d 'Draw the actions from the policy\'s Gaussian (default: its mean)'
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand eval-policy" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand sweep" -l name -d 'The sweep\'s name (parts of other sweeps do not merge with its parts)' -r
complete -c pam -n "__fish_pam_using_subcommand sweep" -l shard -d 'This shard, I of N (default: the Slurm array task\'s, else 1/1)' -r
complete -c pam -n "__fish_pam_using_subcommand sweep" -l jobs -d 'Jobs run at once' -r
complete -c pam -n "__fish_pam_using_subcommand sweep" -l header -d 'The first line of the merged output (e.g. a CSV header)' -r
complete -c pam -n "__fish_pam_using_subcommand sweep" -s o -l output -d 'The part file' -r -F
complete -c pam -n "__fish_pam_using_subcommand sweep" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand sweep" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand sweep" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand merge" -s o -l output -d 'The merged rows (default: stdout)' -r -F
complete -c pam -n "__fish_pam_using_subcommand merge" -l timings -d 'Each job\'s number, line, seconds, shard and host as CSV' -r -F
complete -c pam -n "__fish_pam_using_subcommand merge" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand merge" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand merge" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand check" -l format -d 'Report as text (default) or json (one array of reports)' -r -f -a "text\t''
json\t''"
complete -c pam -n "__fish_pam_using_subcommand check" -l list -d 'Violations listed per column (the rest are counted)' -r
complete -c pam -n "__fish_pam_using_subcommand check" -l input-format -d 'Input format (default: from the extension, else sniffed)' -r -f -a "parquet\t''
mcap\t''
csv\t''"
complete -c pam -n "__fish_pam_using_subcommand check" -l pressure-range -d 'Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX' -r
complete -c pam -n "__fish_pam_using_subcommand check" -l max-angle -d 'Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi)' -r
complete -c pam -n "__fish_pam_using_subcommand check" -l max-gap -d 'Largest step of `t`, in median sample periods, within an episode (a longer one is a gap: dropped data or a spliced file)' -r
complete -c pam -n "__fish_pam_using_subcommand check" -s q -l quiet -d 'Print nothing on stderr but errors (no progress bars, no summaries)'
complete -c pam -n "__fish_pam_using_subcommand check" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c pam -n "__fish_pam_using_subcommand check" -s V -l version -d 'Print version'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "record" -d 'Record a time series from the simulated arm'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "filter" -d 'Zero-phase low-pass filter columns of a time series, optionally adding derivatives'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "subsample" -d 'Select N rows of a time series as a training set'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "plant" -d 'Print the plant\'s effects: what each does, whether it is on, its parameters'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "convert" -d 'Convert a time series between Parquet, MCAP and CSV'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "fit-gp" -d 'Fit GP forward-dynamics models (thesis ch. 3) on a recording'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "eval-nrmse" -d 'Evaluate a model file on a (held-out) recording: NRMSE per joint'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "calibrate" -d 'Calibrate a physics model to measured data'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "diagnose" -d 'Diagnose a model on held-out data: where it fails and which physical effect is missing'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "tune-bo" -d 'Tune the PID + feedforward + co-contraction gains of each joint by Bayesian optimisation (thesis Algorithm 1)'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "pareto" -d 'The non-dominated trials of a tune-bo log (Eq. 2.19), per joint'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "track-vrc" -d 'Track a reference with variance-regularised control (VRC) and a GP forward model'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "replay-balls" -d 'Replay recorded table-tennis ball flights: their spread (Fig. 4.2), drag and launcher'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "train-ppo" -d 'Learn to return (or smash) table-tennis balls with PPO on the simulated arm'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "eval-policy" -d 'Evaluate PPO policies on the table-tennis task: hit and return rates, landings, speeds'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "sweep" -d 'Run one shard of a sweep: the jobs of LIST that are this shard\'s, each as CMD with the job\'s line appended (split at white space, no quoting), and write their output as a part'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "merge" -d 'Merge the parts that `pam sweep` wrote for the shards of one sweep: the header and every job\'s rows in the list\'s order, exactly the bytes of the unsharded run (`--shard 1/1`)'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "check" -d 'Check recordings against the time-series contract and the readers\' plausibility rules'
complete -c pam -n "__fish_pam_using_subcommand help; and not __fish_seen_subcommand_from record filter subsample plant convert fit-gp eval-nrmse calibrate diagnose tune-bo pareto track-vrc replay-balls train-ppo eval-policy sweep merge check help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
