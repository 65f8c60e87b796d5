//! PX4 ULog files (`.ulg`), read with PX4's own parser crate `px4-ulog`.
//!
//! This file is the file layer: it checks the magic bytes, lets `px4-ulog` stream the file and
//! keeps, for the topics asked for (first instance, multi_id 0), every sample's timestamp and
//! fields as f64 columns, plus the parameters (initial values) and a few info strings. A file
//! that is not a ULog, is cut short or holds a malformed record is an error naming the file;
//! nothing here panics on file data. [`super::ulog_rows`] turns the topics into a
//! [`super::FlightLog`] (frames, time base, exclusions, vehicle geometry).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use px4_ulog::stream_parser::model::FlattenedFieldType;
use px4_ulog::stream_parser::{
    LittleEndianParser, Message, ParameterMessage, SimpleCallbackResult,
    read_file_with_simple_callback,
};

pub use super::ulog_rows::{UlogInfo, read_ulog};

/// The first bytes of every ULog file: "ULog", then 0x01 0x12 0x35.
pub const ULOG_MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];

/// Length of the file header (magic, version, start timestamp).
const HEADER_BYTES: usize = 16;

#[derive(Debug, thiserror::Error)]
pub enum UlogError {
    #[error("cannot read {file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error(
        "{file}: not a PX4 ULog file (it starts with {found}, a ULog starts with \"ULog\" 01 12 35)"
    )]
    NotUlog { file: String, found: String },
    #[error("{file}: truncated ULog: {detail}")]
    Truncated { file: String, detail: String },
    #[error("{file}: malformed ULog: {detail}")]
    Malformed { file: String, detail: String },
    #[error("{file}: topic {topic} {why}")]
    Topic {
        file: String,
        topic: String,
        why: String,
    },
    #[error("{file}: {why}")]
    Vehicle { file: String, why: String },
    #[error(transparent)]
    Log(#[from] super::LogError),
}

/// One topic's samples (instance 0): timestamps and every scalar field by flattened name
/// (`q[0]`, `esc[2].esc_rpm`, ...).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Topic {
    /// `timestamp`, µs since boot.
    pub t_us: Vec<u64>,
    pub fields: BTreeMap<String, Vec<f64>>,
}

impl Topic {
    pub fn len(&self) -> usize {
        self.t_us.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_us.is_empty()
    }

    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.fields.get(name).map(|v| v.as_slice())
    }
}

/// What the file layer kept of a ULog.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UlogFile {
    pub file: String,
    /// The topics asked for that the log has, by name.
    pub topics: BTreeMap<String, Topic>,
    /// Every topic in the log with its sample count (all instances).
    pub all_topics: BTreeMap<String, usize>,
    /// Parameters, initial values (ints as f64).
    pub params: BTreeMap<String, f64>,
    /// Parameters that changed in flight (name, number of changes).
    pub changed_params: BTreeMap<String, usize>,
    /// `sys_name`, `ver_hw` and similar info strings.
    pub info: BTreeMap<String, String>,
    /// Logging dropouts: count and total length, ms.
    pub dropouts: (usize, u64),
}

/// Whether `path` is to be read as a ULog: its extension is `.ulg` (then the ULog reader
/// reports a wrong magic), or its first bytes are [`ULOG_MAGIC`].
pub fn looks_like_ulog(path: &Path) -> bool {
    let mut head = [0u8; 7];
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ulg"))
        || std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok_and(|()| head == ULOG_MAGIC)
}

/// A scalar field of a data message as f64 (`None` if the record is too short for it).
fn value(kind: &FlattenedFieldType, data: &[u8], offset: usize) -> Option<f64> {
    let size = match kind {
        FlattenedFieldType::Int8
        | FlattenedFieldType::UInt8
        | FlattenedFieldType::Bool
        | FlattenedFieldType::Char => 1,
        FlattenedFieldType::Int16 | FlattenedFieldType::UInt16 => 2,
        FlattenedFieldType::Int32 | FlattenedFieldType::UInt32 | FlattenedFieldType::Float => 4,
        FlattenedFieldType::Int64 | FlattenedFieldType::UInt64 | FlattenedFieldType::Double => 8,
    };
    let b = data.get(offset..offset.checked_add(size)?)?;
    Some(match kind {
        FlattenedFieldType::Int8 => i8::parse(b) as f64,
        FlattenedFieldType::UInt8 | FlattenedFieldType::Char => u8::parse(b) as f64,
        FlattenedFieldType::Bool => f64::from(u8::parse(b) != 0),
        FlattenedFieldType::Int16 => i16::parse(b) as f64,
        FlattenedFieldType::UInt16 => u16::parse(b) as f64,
        FlattenedFieldType::Int32 => i32::parse(b) as f64,
        FlattenedFieldType::UInt32 => u32::parse(b) as f64,
        FlattenedFieldType::Float => f32::parse(b) as f64,
        FlattenedFieldType::Int64 => i64::parse(b) as f64,
        FlattenedFieldType::UInt64 => u64::parse(b) as f64,
        FlattenedFieldType::Double => f64::parse(b),
    })
}

/// Reads `path`, keeping the samples of the topics in `wanted`.
pub fn read_file(path: &Path, wanted: &[&str]) -> Result<UlogFile, UlogError> {
    let file = path.display().to_string();
    let io = |source| UlogError::Io {
        file: file.clone(),
        source,
    };
    let mut head = Vec::with_capacity(HEADER_BYTES);
    std::fs::File::open(path)
        .map_err(io)?
        .take(HEADER_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    if !head.starts_with(&ULOG_MAGIC[..head.len().min(ULOG_MAGIC.len())]) || head.is_empty() {
        let found: Vec<String> = head.iter().take(7).map(|b| format!("{b:02x}")).collect();
        return Err(UlogError::NotUlog {
            file,
            found: if found.is_empty() {
                "nothing (empty file)".into()
            } else {
                format!("bytes {}", found.join(" "))
            },
        });
    }
    if head.len() < HEADER_BYTES {
        return Err(UlogError::Truncated {
            file,
            detail: format!(
                "{} bytes, shorter than the {HEADER_BYTES}-byte header",
                head.len()
            ),
        });
    }
    let Some(path_str) = path.to_str() else {
        return Err(UlogError::Malformed {
            file,
            detail: "the path is not valid UTF-8".into(),
        });
    };
    let mut out = UlogFile {
        file: file.clone(),
        ..UlogFile::default()
    };
    let mut short_records = 0usize;
    let mut callback = |m: &Message| {
        match m {
            Message::Data(d) => {
                let name = d.flattened_format.message_name();
                *out.all_topics.entry(name.to_string()).or_default() += 1;
                if d.multi_id.value() != 0 || !wanted.contains(&name) {
                    return SimpleCallbackResult::KeepReading;
                }
                let stamp = d.flattened_format.timestamp_field.as_ref().and_then(|f| {
                    let o = f.offset as usize;
                    d.data.get(o..o + 8).map(u64::parse)
                });
                let Some(stamp) = stamp else {
                    short_records += 1;
                    return SimpleCallbackResult::KeepReading;
                };
                let topic = out.topics.entry(name.to_string()).or_default();
                topic.t_us.push(stamp);
                let rows = topic.t_us.len();
                for f in d.flattened_format.field_iter() {
                    let n = &f.flattened_field_name;
                    if n == "timestamp" || n.starts_with("_padding") {
                        continue;
                    }
                    let v = value(&f.field_type, d.data, f.offset as usize).unwrap_or(f64::NAN);
                    let col = topic.fields.entry(n.clone()).or_default();
                    col.resize(rows - 1, f64::NAN);
                    col.push(v);
                }
            }
            Message::ParameterMessage(p) => {
                let (name, v, stage) = match p {
                    ParameterMessage::Float(n, v, s) => (*n, *v as f64, s),
                    ParameterMessage::Int32(n, v, s) => (*n, *v as f64, s),
                };
                match stage {
                    px4_ulog::stream_parser::LogStage::Definitions => {
                        out.params.insert(name.to_string(), v);
                    }
                    px4_ulog::stream_parser::LogStage::Data => {
                        if out.params.get(name) != Some(&v) {
                            *out.changed_params.entry(name.to_string()).or_default() += 1;
                        }
                        out.params.entry(name.to_string()).or_insert(v);
                    }
                }
            }
            Message::InfoMessage(i) if i.type_str.starts_with("char[") => {
                let text = String::from_utf8_lossy(i.value);
                out.info
                    .insert(i.key.to_string(), text.trim_end_matches('\0').to_string());
            }
            Message::DropoutMessage(d) => {
                out.dropouts.0 += 1;
                out.dropouts.1 += d.duration_ms as u64;
            }
            _ => {}
        }
        SimpleCallbackResult::KeepReading
    };
    let completeness = read_file_with_simple_callback(path_str, &mut callback).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            UlogError::Truncated {
                file: file.clone(),
                detail: format!("the header or definitions section is cut short ({e})"),
            }
        } else {
            UlogError::Malformed {
                file: file.clone(),
                detail: format!("the header or definitions section cannot be parsed ({e})"),
            }
        }
    })?;
    match completeness {
        px4_ulog::full_parser::Completeness::Complete => {}
        px4_ulog::full_parser::Completeness::Truncated => {
            return Err(UlogError::Truncated {
                file,
                detail: "the file ends inside a record (cut while being written?)".into(),
            });
        }
        px4_ulog::full_parser::Completeness::MalformedRecord(why) => {
            return Err(UlogError::Malformed {
                file,
                detail: format!("a record of the data section cannot be parsed: {why}"),
            });
        }
    }
    if out.all_topics.is_empty() {
        return Err(UlogError::Malformed {
            file,
            detail: "no data message at all".into(),
        });
    }
    for topic in out.topics.values_mut() {
        let rows = topic.t_us.len();
        for col in topic.fields.values_mut() {
            col.resize(rows, f64::NAN);
        }
    }
    if short_records > 0 {
        tracing::warn!(%file, short_records, "ULog data records without a readable timestamp skipped");
    }
    Ok(out)
}
