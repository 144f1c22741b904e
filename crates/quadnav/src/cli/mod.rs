//! The commands behind the `quadnav` binary, as library functions so that tests and examples call
//! exactly what users run: one module per command, the output helpers here.

pub use crate::error::{error_text, exit_code, UsageError};
pub use crate::overrides::{load, load_with, parse_varies, parse_vary, set_key, Vary};
pub use crate::shard::{shard_manifest, Provenance};
pub use crate::sweep::{
    sweep_pool, sweep_rows, sweep_shard_rows, sweep_summaries, wilson95, worst_row, ComboLabel,
    Shard, SummaryAcc, SweepRow, SweepSummary,
};

#[macro_use]
pub mod io;
mod check;
mod plan;
mod run;
mod sweep;

pub use check::check_summary;
pub use io::{say, write_new_file};
pub use plan::{plan_command, PlannerRow};
pub use run::{
    check_rrd_supported, compare_command, run_command, table_one, write_recording, write_run_folder,
};
pub use sweep::{merge_command, sweep_command};
