//! The channels of a walkertrack recording: topics, schemas and encodings.
//! `docs/recording.md` describes each for users; this is the one place the
//! writer and the reader take them from.

/// A channel as written: topic, schema name, schema encoding and data,
/// message encoding.
#[derive(Debug, Clone, Copy)]
pub struct ChannelSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    pub schema_encoding: &'static str,
    pub schema: &'static [u8],
    pub message_encoding: &'static str,
}

/// Name of the MCAP metadata record holding [`crate::RunMetadata`].
pub const METADATA_NAME: &str = "walkertrack";

/// The metadata record's key holding the CRC-32 (8 hex digits) of its other
/// keys and values: MCAP gives metadata no checksum, and a flipped digit in
/// the calibration would otherwise read as a different, plausible camera.
pub const METADATA_CHECKSUM_KEY: &str = "metadata_crc32";

/// CRC-32 of every key and value but the checksum's own, in key order, each
/// preceded by its length (u32 LE), so no two different maps share a byte
/// string.
pub fn metadata_checksum(map: &std::collections::BTreeMap<String, String>) -> u32 {
    let mut hasher = crc32fast::Hasher::new();
    for (key, value) in map.iter().filter(|(k, _)| k.as_str() != METADATA_CHECKSUM_KEY) {
        for text in [key, value] {
            hasher.update(&(text.len() as u32).to_le_bytes());
            hasher.update(text.as_bytes());
        }
    }
    hasher.finalize()
}

/// Frame ids of the transform tree (REP-105 names): the odometry frame, the
/// robot's axle midpoint, and the camera point.
pub const ODOM_FRAME: &str = "odom";
pub const ROBOT_FRAME: &str = "base_link";
pub const CAMERA_FRAME: &str = "camera";

pub const IMAGE: ChannelSpec = ChannelSpec {
    topic: "/camera/image",
    schema_name: "foxglove.RawImage",
    schema_encoding: "protobuf",
    schema: crate::protobuf::RAW_IMAGE_DESCRIPTOR,
    message_encoding: "protobuf",
};

pub const FRAME_INFO: ChannelSpec = json_channel(
    "/camera/frame_info",
    "walkertrack.FrameInfo",
    br#"{"title":"walkertrack.FrameInfo","description":"Timing of one camera frame; its pixels are the /camera/image message with the same sequence number","type":"object","properties":{"frame":{"type":"integer","description":"source sequence number; a gap means dropped frames"},"capture_time_s":{"type":"number","description":"exposure start, s"},"exposure_s":{"type":"number"},"available_time_s":{"type":"number","description":"when the loop received the frame, s"},"width_px":{"type":"integer"},"height_px":{"type":"integer"}}}"#,
);

pub const ENCODERS: ChannelSpec = json_channel(
    "/robot/encoders",
    "walkertrack.EncoderReading",
    br#"{"title":"walkertrack.EncoderReading","description":"Raw wheel counters as latched; they wrap at the calibration's counter_bits","type":"object","properties":{"time_s":{"type":"number"},"right":{"type":"integer"},"left":{"type":"integer"}}}"#,
);

pub const COMMAND: ChannelSpec = json_channel(
    "/robot/command",
    "walkertrack.WheelCommand",
    br#"{"title":"walkertrack.WheelCommand","description":"Wheel speeds sent to the drive","type":"object","properties":{"time_s":{"type":"number"},"right_m_s":{"type":"number"},"left_m_s":{"type":"number"}}}"#,
);

pub const ODOMETRY: ChannelSpec = ChannelSpec {
    topic: "/robot/odometry",
    schema_name: "foxglove.PoseInFrame",
    schema_encoding: "protobuf",
    schema: crate::protobuf::POSE_IN_FRAME_DESCRIPTOR,
    message_encoding: "protobuf",
};

pub const TRANSFORMS: ChannelSpec = ChannelSpec {
    topic: "/tf",
    schema_name: "foxglove.FrameTransform",
    schema_encoding: "protobuf",
    schema: crate::protobuf::FRAME_TRANSFORM_DESCRIPTOR,
    message_encoding: "protobuf",
};

pub const TRACKER: ChannelSpec = json_channel(
    "/tracker/state",
    "walkertrack.TrackerState",
    br#"{"title":"walkertrack.TrackerState","description":"What the real-time tracker decided for one frame","type":"object","properties":{"frame":{"type":"integer"},"frame_time_s":{"type":"number"},"now_s":{"type":"number"},"mode":{"type":"string","enum":["acquiring","tracking","lost"]},"roi":{"type":["object","null"],"properties":{"u0":{"type":"integer"},"v0":{"type":"integer"},"u1":{"type":"integer"},"v1":{"type":"integer"}}},"detection":{"type":["object","null"],"properties":{"u_px":{"type":"number"},"v_px":{"type":"number"},"area_px":{"type":"number"},"length_px":{"type":"number"},"orientation_rad":{"type":"number"},"confidence":{"type":"number"}}},"walker_ground":{"type":["array","null"],"items":{"type":"number"}},"zone":{"type":["string","null"],"enum":["Inner","Middle","Outer",null]},"driving":{"type":"boolean"},"odometry":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"theta":{"type":"number"}}},"command":{"type":"object","properties":{"time_s":{"type":"number"},"right_m_s":{"type":"number"},"left_m_s":{"type":"number"}}}}}"#,
);

pub const TRUTH: ChannelSpec = json_channel(
    "/truth",
    "walkertrack.Truth",
    br#"{"title":"walkertrack.Truth","description":"Simulator ground truth at a frame's mid-exposure, arena frame","type":"object","properties":{"frame":{"type":"integer"},"time_s":{"type":"number"},"walker":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"theta":{"type":"number"}}},"walker_moving":{"type":"boolean"},"robot":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"theta":{"type":"number"}}},"camera":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"theta":{"type":"number"}}},"walker_u_px":{"type":"number"},"walker_v_px":{"type":"number"}}}"#,
);

pub const TRUTH_WALKER: ChannelSpec = ChannelSpec {
    topic: "/truth/walker",
    schema_name: "foxglove.PoseInFrame",
    schema_encoding: "protobuf",
    schema: crate::protobuf::POSE_IN_FRAME_DESCRIPTOR,
    message_encoding: "protobuf",
};

pub const EVENTS: ChannelSpec = json_channel(
    "/events",
    "walkertrack.Event",
    br#"{"title":"walkertrack.Event","description":"Something that happened to the run: start, stop and why, faults","type":"object","properties":{"time_s":{"type":"number"},"kind":{"type":"string"},"message":{"type":"string"}}}"#,
);

/// Every channel, in the order the writer adds them.
pub const ALL: [ChannelSpec; 10] = [
    IMAGE,
    FRAME_INFO,
    ENCODERS,
    COMMAND,
    ODOMETRY,
    TRANSFORMS,
    TRACKER,
    TRUTH,
    TRUTH_WALKER,
    EVENTS,
];

const fn json_channel(topic: &'static str, schema_name: &'static str, schema: &'static [u8]) -> ChannelSpec {
    ChannelSpec {
        topic,
        schema_name,
        schema_encoding: "jsonschema",
        schema,
        message_encoding: "json",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_schemas_are_json() {
        for spec in ALL.iter().filter(|s| s.schema_encoding == "jsonschema") {
            let parsed: Result<serde_json::Value, _> = serde_json::from_slice(spec.schema);
            assert!(parsed.is_ok(), "{}: {parsed:?}", spec.topic);
        }
    }
}
