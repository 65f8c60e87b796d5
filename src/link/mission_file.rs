//! Mission files as ground stations save them: QGroundControl `.plan` (JSON) and `QGC WPL 110`
//! text. Both become MISSION_ITEM_INT items, checked later like an upload.
//!
//! * `.plan`: `mission.items[]` of `SimpleItem`s (`command`, `frame`, `params[7]` with `null`
//!   for NaN, `autoContinue`). Float frames become their INT twins (3 -> 6, 0 -> 5), as QGC does
//!   when it uploads. `ComplexItem`s (surveys) are refused.
//! * `QGC WPL 110`: one tab-separated line per item, `seq current frame command p1 p2 p3 p4 x y z
//!   autocontinue`; the first line is the home position (QGC writes it there) and is skipped.

use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMissionType};
use num_traits::FromPrimitive;
use serde_json::Value;

use super::convert::GeoFrame;

fn int_frame(frame: u64) -> Option<MavFrame> {
    let f = match frame {
        0 => 5,
        3 => 6,
        10 => 11,
        other => other,
    };
    MavFrame::from_u64(f)
}

fn item(
    seq: usize,
    command: u64,
    frame: u64,
    p: [f64; 7],
    autocontinue: bool,
) -> Result<MISSION_ITEM_INT_DATA, String> {
    let command = MavCmd::from_u64(command)
        .ok_or_else(|| format!("item {seq}: unknown command {command}"))?;
    let frame = int_frame(frame).ok_or_else(|| format!("item {seq}: unknown frame {frame}"))?;
    let global = matches!(
        frame,
        MavFrame::MAV_FRAME_GLOBAL_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    );
    let xy = |v: f64| {
        if global {
            GeoFrame::e7_from_deg(v)
        } else {
            v as i32
        }
    };
    Ok(MISSION_ITEM_INT_DATA {
        param1: p[0] as f32,
        param2: p[1] as f32,
        param3: p[2] as f32,
        param4: p[3] as f32,
        x: if p[4].is_finite() { xy(p[4]) } else { 0 },
        y: if p[5].is_finite() { xy(p[5]) } else { 0 },
        z: p[6] as f32,
        seq: seq as u16,
        command,
        target_system: 0,
        target_component: 0,
        frame,
        current: u8::from(seq == 0),
        autocontinue: u8::from(autocontinue),
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

/// Parses a QGC `.plan` file.
pub fn parse_plan(text: &str) -> Result<Vec<MISSION_ITEM_INT_DATA>, String> {
    let doc: Value = serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
    if doc.get("fileType").and_then(Value::as_str) != Some("Plan") {
        return Err("not a QGC plan (fileType must be \"Plan\")".into());
    }
    let items = doc
        .get("mission")
        .and_then(|m| m.get("items"))
        .and_then(Value::as_array)
        .ok_or("mission.items is missing")?;
    let mut out = Vec::with_capacity(items.len());
    for (seq, it) in items.iter().enumerate() {
        if it.get("type").and_then(Value::as_str) != Some("SimpleItem") {
            return Err(format!(
                "item {seq}: only SimpleItem is supported (surveys and other complex items are not)"
            ));
        }
        let command = it
            .get("command")
            .and_then(Value::as_u64)
            .ok_or(format!("item {seq}: command missing"))?;
        let frame = it
            .get("frame")
            .and_then(Value::as_u64)
            .ok_or(format!("item {seq}: frame missing"))?;
        let params = it
            .get("params")
            .and_then(Value::as_array)
            .ok_or(format!("item {seq}: params missing"))?;
        if params.len() != 7 {
            return Err(format!(
                "item {seq}: params needs 7 entries, found {}",
                params.len()
            ));
        }
        let mut p = [f64::NAN; 7];
        for (k, v) in params.iter().enumerate() {
            p[k] = match v {
                Value::Null => f64::NAN,
                v => v
                    .as_f64()
                    .ok_or(format!("item {seq}: params[{k}] is not a number"))?,
            };
        }
        let autocontinue = it
            .get("autoContinue")
            .and_then(Value::as_bool)
            .unwrap_or(true);
        out.push(item(seq, command, frame, p, autocontinue)?);
    }
    Ok(out)
}

/// Parses a `QGC WPL 110` file (the first item, home, is skipped).
pub fn parse_wpl(text: &str) -> Result<Vec<MISSION_ITEM_INT_DATA>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, l)) if l.trim().starts_with("QGC WPL 110") => {}
        _ => return Err("first line must be \"QGC WPL 110\"".into()),
    }
    let mut out = Vec::new();
    for (index, (n, line)) in lines.enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 12 {
            return Err(format!(
                "line {}: expected 12 fields, found {}",
                n + 1,
                f.len()
            ));
        }
        let num = |k: usize| {
            f[k].parse::<f64>()
                .map_err(|_| format!("line {}: field {} is not a number", n + 1, k + 1))
        };
        if index == 0 {
            continue; // home
        }
        let mut p = [0.0; 7];
        for (k, v) in p.iter_mut().enumerate() {
            *v = num(4 + k)?;
        }
        let (frame, command, auto) = (num(2)?, num(3)?, num(11)?);
        out.push(item(
            out.len(),
            command as u64,
            frame as u64,
            p,
            auto != 0.0,
        )?);
    }
    Ok(out)
}

/// Reads a mission file, choosing the format from its content.
pub fn load(path: &std::path::Path) -> Result<Vec<MISSION_ITEM_INT_DATA>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let parsed = if text.trim_start().starts_with('{') {
        parse_plan(&text)
    } else {
        parse_wpl(&text)
    };
    parsed.map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_and_wpl_give_the_same_items() {
        let plan = r#"{"fileType":"Plan","version":1,"groundStation":"QGroundControl",
          "mission":{"items":[
            {"type":"SimpleItem","command":22,"frame":3,"params":[0,0,0,null,47.5,8.5,2.0],"autoContinue":true,"doJumpId":1},
            {"type":"SimpleItem","command":16,"frame":3,"params":[1,0.3,0,null,47.50001,8.5,2.0],"autoContinue":true,"doJumpId":2}],
          "plannedHomePosition":[47.5,8.5,488],"cruiseSpeed":2,"hoverSpeed":2,"firmwareType":12,"vehicleType":2,"version":2}}"#;
        let wpl = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.5\t8.5\t488\t1\n\
                   1\t0\t3\t22\t0\t0\t0\tnan\t47.5\t8.5\t2.0\t1\n\
                   2\t0\t3\t16\t1\t0.3\t0\tnan\t47.50001\t8.5\t2.0\t1\n";
        let a = parse_plan(plan).unwrap();
        let b = parse_wpl(wpl).unwrap();
        assert_eq!(a.len(), 2);
        assert_eq!(a[1].frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
        assert_eq!(a[1].x, 475_000_100);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (x.command, x.frame, x.x, x.y, x.z, x.seq),
                (y.command, y.frame, y.x, y.y, y.z, y.seq)
            );
            assert!(x.param4.is_nan() && y.param4.is_nan());
        }
    }

    #[test]
    fn broken_files_name_the_problem() {
        assert!(parse_plan("{").unwrap_err().contains("JSON"));
        assert!(
            parse_plan(r#"{"fileType":"Plan","mission":{"items":[{"type":"ComplexItem"}]}}"#)
                .unwrap_err()
                .contains("SimpleItem")
        );
        assert!(
            parse_wpl("QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0 1\n1 0 3 16 x 0 0 0 0 0 0 1\n")
                .unwrap_err()
                .contains("line 3")
        );
        assert!(parse_wpl("hello").is_err());
        assert!(
            parse_wpl("QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0 1\n1 0 3 65000 0 0 0 0 0 0 0 1\n")
                .unwrap_err()
                .contains("unknown command")
        );
    }
}
