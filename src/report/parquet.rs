//! crossings.parquet: the columns of crossings.csv ([`CROSSINGS_HEADER`]), in its order and
//! with its names, as typed columns (text Utf8, `replication` UInt32, `bottomed_out` Boolean,
//! every number Float64 as computed), zstd-compressed. Rows are gathered into record batches of
//! [`BATCH_ROWS`] and written in row groups of [`ROW_GROUP_ROWS`], so the memory a run holds
//! for them is bounded whatever the number of crossings.
//!
//! [`CROSSINGS_HEADER`]: super::csv::CROSSINGS_HEADER

use crate::batch::{CrossingRow, Unit};
use crate::scenario::Scenario;
use ::parquet::arrow::ArrowWriter;
use ::parquet::basic::{Compression, ZstdLevel};
use ::parquet::errors::ParquetError;
use ::parquet::file::properties::WriterProperties;
use anyhow::{Context, Result};
use arrow_array::builder::{
    ArrayBuilder, BooleanBuilder, Float64Builder, StringBuilder, UInt32Builder,
};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use std::io::Write;
use std::sync::Arc;

/// Rows gathered before they are handed to the Parquet writer as one record batch (its size
/// changes the memory held, not the file's bytes).
pub const BATCH_ROWS: usize = 8_192;

/// Rows of a row group: the writer holds one row group, encoded, until it is full. On the
/// scenario of `cargo xtask memory` (320 245 crossings) 65 536 rows peaked 17 MB above a run
/// writing crossings.csv; 262 144 rows made a file 1 % smaller for 17 MB more.
pub const ROW_GROUP_ROWS: usize = 8 * BATCH_ROWS;

/// The file's schema: crossings.csv's columns, each with its type, none nullable.
pub fn crossings_schema() -> Schema {
    let text = |name| Field::new(name, DataType::Utf8, false);
    let number = |name| Field::new(name, DataType::Float64, false);
    Schema::new(vec![
        text("day_type"),
        Field::new("replication", DataType::UInt32, false),
        number("time_s"),
        text("site"),
        text("lane"),
        text("vehicle_id"),
        text("vehicle"),
        number("speed_mps"),
        number("waited_s"),
        number("energy_load_j"),
        number("energy_gen_j"),
        number("peak_power_load_w"),
        number("max_stroke_m"),
        Field::new("bottomed_out", DataType::Boolean, false),
        number("peak_body_accel_g"),
        number("tyre_work_j"),
        number("wk_peak_ms2"),
        number("mtvv_ms2"),
        number("vdv_ms175"),
    ])
}

/// Zstd, row groups of [`ROW_GROUP_ROWS`], and dictionaries for the columns that repeat (the
/// floats, nearly all distinct, would fill a dictionary per row group for nothing).
fn properties(schema: &Schema) -> WriterProperties {
    let mut properties = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
        .set_dictionary_enabled(false);
    for field in schema.fields() {
        if field.data_type() == &DataType::Utf8 {
            properties =
                properties.set_column_dictionary_enabled(field.name().as_str().into(), true);
        }
    }
    properties.build()
}

/// The rows of the record batch being gathered, a builder per column of [`crossings_schema`].
#[derive(Default)]
struct Columns {
    day_type: StringBuilder,
    replication: UInt32Builder,
    time_s: Float64Builder,
    site: StringBuilder,
    lane: StringBuilder,
    vehicle_id: StringBuilder,
    vehicle: StringBuilder,
    speed_mps: Float64Builder,
    waited_s: Float64Builder,
    energy_load_j: Float64Builder,
    energy_gen_j: Float64Builder,
    peak_power_load_w: Float64Builder,
    max_stroke_m: Float64Builder,
    bottomed_out: BooleanBuilder,
    peak_body_accel_g: Float64Builder,
    tyre_work_j: Float64Builder,
    wk_peak_ms2: Float64Builder,
    mtvv_ms2: Float64Builder,
    vdv_ms175: Float64Builder,
}

impl Columns {
    fn push(&mut self, scenario: &Scenario, unit: &Unit, r: &CrossingRow) {
        let site = &scenario.sites[unit.site];
        self.day_type.append_value(&unit.day_type);
        self.replication.append_value(unit.replication);
        self.time_s.append_value(r.time_s);
        self.site.append_value(&site.id);
        self.lane.append_value(&site.lanes[unit.lane].id);
        self.vehicle_id.append_value(&r.vehicle_id);
        self.vehicle.append_value(&r.vehicle);
        self.speed_mps.append_value(r.speed_mps);
        self.waited_s.append_value(r.waited_s);
        self.energy_load_j.append_value(r.energy_load_j);
        self.energy_gen_j.append_value(r.energy_gen_j);
        self.peak_power_load_w.append_value(r.peak_power_load_w);
        self.max_stroke_m.append_value(r.max_stroke_m);
        self.bottomed_out.append_value(r.bottomed_out);
        self.peak_body_accel_g.append_value(r.peak_body_accel_g);
        self.tyre_work_j.append_value(r.tyre_work_j);
        self.wk_peak_ms2.append_value(r.wk_peak_ms2);
        self.mtvv_ms2.append_value(r.mtvv_ms2);
        self.vdv_ms175.append_value(r.vdv_ms175);
    }

    fn len(&self) -> usize {
        self.replication.len()
    }

    /// The rows gathered, as arrays in the schema's order; the builders start again empty.
    fn take(&mut self) -> Vec<ArrayRef> {
        vec![
            Arc::new(self.day_type.finish()),
            Arc::new(self.replication.finish()),
            Arc::new(self.time_s.finish()),
            Arc::new(self.site.finish()),
            Arc::new(self.lane.finish()),
            Arc::new(self.vehicle_id.finish()),
            Arc::new(self.vehicle.finish()),
            Arc::new(self.speed_mps.finish()),
            Arc::new(self.waited_s.finish()),
            Arc::new(self.energy_load_j.finish()),
            Arc::new(self.energy_gen_j.finish()),
            Arc::new(self.peak_power_load_w.finish()),
            Arc::new(self.max_stroke_m.finish()),
            Arc::new(self.bottomed_out.finish()),
            Arc::new(self.peak_body_accel_g.finish()),
            Arc::new(self.tyre_work_j.finish()),
            Arc::new(self.wk_peak_ms2.finish()),
            Arc::new(self.mtvv_ms2.finish()),
            Arc::new(self.vdv_ms175.finish()),
        ]
    }
}

/// crossings.parquet, written a record batch at a time as the batch hands over each unit. The
/// bytes depend on the rows alone (no time or host is written), so they are the same for any
/// thread count.
pub struct CrossingsParquet<W: Write + Send> {
    writer: ArrowWriter<W>,
    schema: SchemaRef,
    columns: Columns,
}

impl<W: Write + Send> CrossingsParquet<W> {
    pub fn new(out: W) -> Result<Self> {
        let schema = Arc::new(crossings_schema());
        let writer = ArrowWriter::try_new(out, schema.clone(), Some(properties(&schema)))
            .map_err(write_error)?;
        Ok(Self {
            writer,
            schema,
            columns: Columns::default(),
        })
    }

    pub fn add_unit(
        &mut self,
        scenario: &Scenario,
        unit: &Unit,
        rows: &[CrossingRow],
    ) -> Result<()> {
        for r in rows {
            self.columns.push(scenario, unit, r);
            if self.columns.len() == BATCH_ROWS {
                self.write_batch()?;
            }
        }
        Ok(())
    }

    /// Hands the rows gathered to the writer as one record batch.
    fn write_batch(&mut self) -> Result<()> {
        let batch = RecordBatch::try_new(self.schema.clone(), self.columns.take())
            .context("cannot write crossings.parquet")?;
        self.writer.write(&batch).map_err(write_error)
    }

    /// Writes the last rows and the footer (a file of no row group when there was no crossing).
    pub fn finish(mut self) -> Result<()> {
        if self.columns.len() > 0 {
            self.write_batch()?;
        }
        self.writer.close().map_err(write_error)?;
        Ok(())
    }
}

/// A failed write, naming the file; an I/O error is said as itself, not as Parquet's
/// "External: ...".
fn write_error(e: ParquetError) -> anyhow::Error {
    let cause = match e {
        ParquetError::External(inner) => anyhow::Error::from_boxed(inner),
        other => other.into(),
    };
    cause.context("cannot write crossings.parquet")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::csv::CROSSINGS_HEADER;
    use ::parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    #[test]
    fn the_columns_are_those_of_crossings_csv() {
        let schema = crossings_schema();
        let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
        assert_eq!(names, CROSSINGS_HEADER);
        let arrays = Columns::default().take();
        assert!(RecordBatch::try_new(Arc::new(schema), arrays).is_ok());
    }

    fn row(i: usize) -> CrossingRow {
        CrossingRow {
            time_s: i as f64,
            waited_s: 0.0,
            vehicle_id: format!("car{i}"),
            vehicle: "class-c".into(),
            speed_mps: 2.2,
            energy_load_j: 600.0,
            energy_gen_j: 700.0,
            peak_power_load_w: 900.0,
            max_stroke_m: 0.05,
            bottomed_out: false,
            peak_body_accel_g: 0.3,
            wk_peak_ms2: 2.5,
            mtvv_ms2: 0.8,
            vdv_ms175: 1.2,
            tyre_work_j: 800.0,
            source: crate::batch::Source::Table,
        }
    }

    #[test]
    fn rows_go_in_row_groups_of_bounded_size_and_the_file_carries_no_time() {
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::write(
            dir.path().join("scenario.toml"),
            "[scenario]\nname = \"t\"\n[calendar]\nyear = 2027\n[[site]]\nid = \"a\"\n",
        )
        .expect("write");
        let scenario = Scenario::load(dir.path(), None).expect("scenario");
        let unit = Unit {
            site: 0,
            lane: 0,
            day_type: "weekday".into(),
            replication: 0,
        };
        let rows: Vec<CrossingRow> = (0..ROW_GROUP_ROWS + BATCH_ROWS + 7).map(row).collect();
        let path = dir.path().join("crossings.parquet");
        let file = std::fs::File::create(&path).expect("file");
        let mut writer = CrossingsParquet::new(file).expect("writer");
        // Handed over in units of uneven size, as the batch does.
        for chunk in rows.chunks(10_000) {
            writer.add_unit(&scenario, &unit, chunk).expect("rows");
        }
        writer.finish().expect("finish");
        let file = std::fs::File::open(&path).expect("file");
        let reader = ParquetRecordBatchReaderBuilder::try_new(file).expect("parquet");
        let metadata = reader.metadata().file_metadata();
        let groups: Vec<i64> = reader
            .metadata()
            .row_groups()
            .iter()
            .map(|g| g.num_rows())
            .collect();
        assert_eq!(groups, [ROW_GROUP_ROWS as i64, (BATCH_ROWS + 7) as i64]);
        assert_eq!(
            metadata.created_by(),
            Some(::parquet::file::properties::DEFAULT_CREATED_BY)
        );
        let keys: Vec<&str> = metadata
            .key_value_metadata()
            .into_iter()
            .flatten()
            .map(|kv| kv.key.as_str())
            .collect();
        assert_eq!(keys, ["ARROW:schema"], "the arrow schema alone");
    }
}
